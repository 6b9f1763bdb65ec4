// The agent host's Zenoh binding in one include: Session, Publisher, Subscriber, Queryable,
// QoS presets of protocol/bus.md.
#pragma once

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/error.hpp"
#include "agent_host/bus/publisher.hpp"
#include "agent_host/bus/qos.hpp"
#include "agent_host/bus/queryable.hpp"
#include "agent_host/bus/session.hpp"
#include "agent_host/bus/subscriber.hpp"
