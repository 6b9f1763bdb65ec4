// firmware_api.cpp: dlopen/dlsym of the firmware host library, once per path.
#include "firmware_api.hpp"

#include <dlfcn.h>

#include <map>
#include <mutex>
#include <stdexcept>

namespace hil {

namespace {
template <typename F>
void bind(void *lib, const char *name, F &fn)
{
    void *sym = dlsym(lib, name);
    if (!sym)
        throw std::runtime_error(std::string("firmware host library lacks ") + name);
    fn = reinterpret_cast<F>(sym);
}
}  // namespace

const FirmwareApi &FirmwareApi::load(const std::string &path)
{
    static std::mutex mu;
    static std::map<std::string, FirmwareApi> loaded;
    std::lock_guard<std::mutex> lock(mu);
    auto it = loaded.find(path);
    if (it != loaded.end())
        return it->second;
    void *lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);   // the same handle ctypes holds
    if (!lib)
        throw std::runtime_error("cannot load the firmware host library " + path + ": " + dlerror());
    FirmwareApi api;
    bind(lib, "epuck_host_uart_in", api.uart_in);
    bind(lib, "epuck_host_uart_out", api.uart_out);
    bind(lib, "epuck_host_run", api.run);
    bind(lib, "epuck_host_reset_requested", api.reset_requested);
    bind(lib, "epuck_host_motor_steps", api.motor_steps);
    bind(lib, "epuck_host_set_ir", api.set_ir);
    bind(lib, "epuck_host_set_camera", api.set_camera);
    return loaded.emplace(path, api).first->second;
}

}  // namespace hil
