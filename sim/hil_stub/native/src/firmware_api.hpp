// firmware_api.hpp: the firmware host port's C API (firmware/epuck_dspic/hal/host/epuck_host.h)
// reached through the shared library the Python side already loaded, so the native world and
// the ctypes binding drive the same firmware instances.
#pragma once

#include <string>

#include "epuck_host.h"

namespace hil {

struct FirmwareApi {
    size_t (*uart_in)(epuck_host *, const uint8_t *, size_t) = nullptr;
    size_t (*uart_out)(epuck_host *, uint8_t *, size_t) = nullptr;
    void (*run)(epuck_host *, uint32_t) = nullptr;
    int (*reset_requested)(epuck_host *) = nullptr;
    int64_t (*motor_steps)(const epuck_host *, int) = nullptr;
    void (*set_ir)(epuck_host *, unsigned, uint16_t, uint16_t) = nullptr;
    void (*set_camera)(epuck_host *, epuck_host_frame_fn, void *) = nullptr;

    // Throws std::runtime_error naming the library or the missing symbol.
    static const FirmwareApi &load(const std::string &path);
};

}  // namespace hil
