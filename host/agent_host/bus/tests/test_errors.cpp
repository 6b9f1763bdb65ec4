// Bad input gives a clear error, never a crash: endpoints in use or malformed, missing or bad
// config files (including unknown keys), invalid key expressions, and closed sessions.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "agent_host/bus/bus.hpp"
#include "bus_test_util.hpp"

using namespace agent::bus;

namespace {

// Runs f, which must throw agent::bus::Error; returns it for inspection.
template <class F>
Error expect_error(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no agent::bus::Error thrown";
  return Error(0, "");
}

std::string temp_file(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST(BusErrors, ListenEndpointInUseIsReported) {
  const auto ep = bus_test::loopback_endpoint();
  Session first = Session::listen_on(ep);
  const Error e = expect_error([&] { Session::listen_on(ep); });
  EXPECT_EQ(e.code(), ZSHIM_E_OPEN);
  EXPECT_TRUE(contains(e.what(), "in use")) << e.what();
}

TEST(BusErrors, MalformedEndpointAndModeAreConfigErrors) {
  const Error ep = expect_error([] { Session::connect_to("tcp-127.0.0.1-7000"); });
  EXPECT_EQ(ep.code(), ZSHIM_E_CONFIG);
  EXPECT_TRUE(contains(ep.what(), "tcp-127.0.0.1-7000")) << ep.what();
  SessionOptions o;
  o.mode = "server";
  const Error mode = expect_error([&] { Session s(o); });
  EXPECT_EQ(mode.code(), ZSHIM_E_CONFIG);
  EXPECT_TRUE(contains(mode.what(), "server")) << mode.what();
}

TEST(BusErrors, ClientWithNobodyListeningFailsToOpen) {
  const Error e = expect_error([] { Session::connect_to(bus_test::loopback_endpoint()); });
  EXPECT_EQ(e.code(), ZSHIM_E_OPEN) << e.what();
}

TEST(BusErrors, ConfigFileMissingBadOrWithUnknownKey) {
  const Error missing = expect_error([] { Session::from_config_file("/nonexistent/zenoh.json5"); });
  EXPECT_EQ(missing.code(), ZSHIM_E_CONFIG);
  EXPECT_TRUE(contains(missing.what(), "not found")) << missing.what();

  const auto bad = temp_file("bus_bad.json5", "{ mode: \"peer\", listen: { endpoints: [ }");
  const Error syntax = expect_error([&] { Session::from_config_file(bad); });
  EXPECT_EQ(syntax.code(), ZSHIM_E_CONFIG);
  EXPECT_TRUE(contains(syntax.what(), bad)) << syntax.what();

  const auto unknown = temp_file("bus_unknown.json5", "{ mode: \"peer\", lisen: { endpoints: [] } }");
  const Error key = expect_error([&] { Session::from_config_file(unknown); });
  EXPECT_EQ(key.code(), ZSHIM_E_CONFIG);
  EXPECT_TRUE(contains(key.what(), "lisen")) << key.what();
}

TEST(BusErrors, ConfigFileOpensSessionWithItsEndpoint) {
  const auto ep = bus_test::loopback_endpoint();
  const auto path = temp_file("bus_ok.json5", "{ mode: \"peer\", listen: { endpoints: [\"" + ep +
                                                  "\"] }, scouting: { multicast: { enabled: false } } }");
  Session server = Session::from_config_file(path);
  EXPECT_NO_THROW(Session::connect_to(ep));
}

TEST(BusErrors, ConfigFileCheckOpensNothingAndSaysWhatIsWrong) {
  const Error missing = expect_error([] { Session::check_config_file("/nonexistent/zenoh.json5"); });
  EXPECT_EQ(missing.code(), ZSHIM_E_CONFIG);
  EXPECT_TRUE(contains(missing.what(), "/nonexistent/zenoh.json5")) << missing.what();
  const auto unknown = temp_file("bus_check_unknown.json5", "{ mode: \"client\", conect: { endpoints: [] } }");
  const Error key = expect_error([&] { Session::check_config_file(unknown); });
  EXPECT_TRUE(contains(key.what(), "conect")) << key.what();
  // A good client config naming an endpoint nobody listens on: accepted, since nothing is opened.
  const auto ok = temp_file("bus_check_ok.json5", "{ mode: \"client\", connect: { endpoints: [\"" +
                                                      bus_test::loopback_endpoint() + "\"] } }");
  EXPECT_NO_THROW(Session::check_config_file(ok));
}

TEST(BusErrors, InvalidKeyExpressionsThrowOrReturnCodes) {
  Session s = Session::listen_on(bus_test::loopback_endpoint());  // loopback only, never [::]
  for (const std::string bad : {"", "mas//pose", "mas/pose/", "mas/**/**", "mas/po*se?"}) {
    const Error e = expect_error([&] { s.declare_publisher(bad); });
    EXPECT_EQ(e.code(), ZSHIM_E_KEYEXPR) << "'" << bad << "': " << e.what();
    EXPECT_THROW(s.declare_subscriber(bad, [](const Sample&) {}), Error);
    EXPECT_THROW(s.declare_queryable(bad, [](const Query&) {}), Error);
    EXPECT_EQ(s.put(bad, std::string_view("x")), ZSHIM_E_KEYEXPR);
    EXPECT_THROW(s.get(bad), Error);
  }
  EXPECT_EQ(zshim_keyexpr_check("mas/pose/*"), 1);
  EXPECT_EQ(zshim_keyexpr_check("mas//pose"), 0);
}

TEST(BusErrors, AbiCheckCatchesStructSizeDrift) {
  EXPECT_EQ(zshim_abi_check(sizeof(zshim_session_options), sizeof(zshim_qos)), ZSHIM_OK);
  EXPECT_EQ(zshim_abi_check(sizeof(zshim_session_options) + 8, sizeof(zshim_qos)), ZSHIM_E_ARG);
  EXPECT_TRUE(contains(zshim_last_error(), "zshim_session_options")) << zshim_last_error();
  EXPECT_EQ(zshim_abi_check(sizeof(zshim_session_options), 4), ZSHIM_E_ARG);
}

TEST(BusErrors, NullArgumentsAtTheCAbiReturnCodes) {
  zshim_session* s = nullptr;
  EXPECT_EQ(zshim_session_open(nullptr, nullptr), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_publisher_declare(nullptr, "k", nullptr, nullptr), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_publisher_put(nullptr, nullptr, 0), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_put(nullptr, "k", nullptr, 0, nullptr), ZSHIM_E_NULL);
  const std::string ep = bus_test::loopback_endpoint();
  const char* listen[] = {ep.c_str()};
  zshim_session_options o{};
  o.listen = listen;
  o.n_listen = 1;
  ASSERT_EQ(zshim_session_open(&o, &s), ZSHIM_OK) << zshim_last_error();
  zshim_subscriber* sub = nullptr;
  EXPECT_EQ(zshim_subscriber_declare(s, "k", nullptr, nullptr, &sub), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_subscriber_declare(s, nullptr, nullptr, nullptr, &sub), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_put(s, "k", nullptr, 5, nullptr), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_put(s, "mas/\xff\xfe", nullptr, 0, nullptr), ZSHIM_E_ARG);  // not UTF-8
  EXPECT_EQ(zshim_keyexpr_check("mas/\xc3"), ZSHIM_E_ARG);
  const zshim_qos bad{9, 0, 0, 0};
  EXPECT_EQ(zshim_put(s, "k", nullptr, 0, &bad), ZSHIM_E_ARG);
  EXPECT_EQ(zshim_get(s, "k", nullptr, 0, 10, nullptr, nullptr), ZSHIM_E_NULL);
  EXPECT_EQ(zshim_query_reply(nullptr, nullptr, nullptr, 0), ZSHIM_E_NULL);
  EXPECT_STRNE(zshim_last_error(), "");
  EXPECT_EQ(zshim_subscriber_undeclare(nullptr), ZSHIM_OK);
  EXPECT_EQ(zshim_session_close(s), ZSHIM_OK);
}

TEST(BusErrors, ClosedSessionRefusesWork) {
  Session s = Session::listen_on(bus_test::loopback_endpoint());  // loopback only, never [::]
  Publisher p = s.declare_publisher("mas/test/closed");
  s.close();
  EXPECT_THROW(s.declare_publisher("mas/test/closed"), Error);
  EXPECT_LT(s.put("mas/test/closed", Bytes()), 0);
  EXPECT_EQ(p.put(std::string_view("late")), ZSHIM_E_CLOSED);  // inert publisher: a code, no crash
  EXPECT_NE(last_error().find("closed"), std::string::npos) << last_error();
}
