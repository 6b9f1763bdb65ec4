// module.cpp: hil_world, the Python binding of the native world (pybind11). run() releases
// the GIL, so the stub's servers and control socket keep running while the world steps.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>

#include "world.hpp"

namespace py = pybind11;
using namespace hil;

namespace {
Rgb rgb(py::sequence s)
{
    if (py::len(s) != 3)
        throw py::value_error("a colour is 3 numbers");
    return {s[0].cast<double>(), s[1].cast<double>(), s[2].cast<double>()};
}

py::bytes as_bytes(const std::vector<uint8_t> &v)
{
    return py::bytes(reinterpret_cast<const char *>(v.data()), v.size());
}
}  // namespace

PYBIND11_MODULE(hil_world, m)
{
    m.doc() = "Native world of the HIL stub and the batch simulator (sim/hil_stub/native)";
    py::class_<World>(m, "World")
        .def(py::init<double, double, int>(), py::arg("dt"), py::arg("robot_radius"), py::arg("ticks_per_step"))
        .def("add_box", [](World &w, double x, double z, double cos_rot, double sin_rot, double hx, double hz,
                           double height, py::sequence colour, double reflect) {
            Solid s;
            s.x = x; s.z = z; s.c = cos_rot; s.s = sin_rot; s.hx = hx; s.hz = hz;
            s.height = height; s.colour = rgb(colour); s.reflect = reflect;
            w.add_solid(s);
        })
        .def("add_circle", [](World &w, double x, double z, double r, double height, py::sequence colour,
                              double reflect) {
            Solid s;
            s.circle = true; s.x = x; s.z = z; s.r = r; s.height = height; s.colour = rgb(colour);
            s.reflect = reflect;
            w.add_solid(s);
        })
        .def("set_ir", [](World &w, double noise, double noise_near, double ambient, double ambient_noise,
                          int rays, double aperture, double fade_to, double rate_hz) {
            if (!(rate_hz > 0) || rays < 1 || !(fade_to > 7.0))
                throw py::value_error("ir: rate_hz > 0, rays >= 1 and fade_to > 7 cm");
            w.set_ir({noise, noise_near, ambient, ambient_noise, rays, aperture, fade_to, rate_hz});
        })
        .def("set_camera", [](World &w, double hfov, double height, double noise, double robot_height,
                              py::sequence floor, double checker, py::sequence checker_colour,
                              py::sequence background) {
            w.set_camera({hfov, height, noise, robot_height},
                         {rgb(floor), checker, rgb(checker_colour), rgb(background)});
        })
        .def("add_robot", [](World &w, double x, double z, double phi, double dR, double dL, double dB,
                             py::sequence colour, double link_rate, uint64_t seed) {
            RobotSetup s;
            s.start = {x, z, phi}; s.drive = {dR, dL, dB}; s.colour = rgb(colour);
            s.link_rate = link_rate; s.seed = seed;
            return w.add_robot(s);
        })
        .def("attach_firmware", &World::attach_firmware)
        .def("detach_firmware", &World::detach_firmware)
        .def("run", [](World &w, int n, double stop_at) {
            std::vector<ResetEvent> resets;
            int done;
            {
                py::gil_scoped_release release;
                done = w.run(n, stop_at, resets);
            }
            py::list ev, booting;
            for (const auto &e : resets)
                ev.append(py::make_tuple(e.robot, e.t));
            for (int i = 0; i < w.size(); i++)
                if (w.mode(i) == Mode::Boot)
                    booting.append(i);
            return py::make_tuple(done, ev, booting);
        }, "Step up to n physics steps, stopping after the step that reaches stop_at (sim s). "
           "Returns (steps done, [(robot index, sim time of a firmware reset)], [indices of the "
           "robots in their bootloader]).")
        .def_property_readonly("t", &World::t)
        .def_property_readonly("steps", &World::steps)
        .def("__len__", &World::size)
        .def("pose", [](World &w, int i) {
            const Body &b = w.body(i);
            return py::make_tuple(b.x, b.z, b.phi);
        })
        .def("poses", [](World &w) {
            py::list out;
            for (const Body &b : w.bodies())
                out.append(py::make_tuple(b.x, b.z, b.phi));
            return out;
        }, "[(x, z, phi)] of every robot, in robot order")
        .def("set_pose", [](World &w, int i, double x, double z, double phi) { w.body(i) = {x, z, phi}; })
        .def("from_host", [](World &w, int i, py::bytes data, double t) {
            std::string s = data;
            w.link(i).from_host(reinterpret_cast<const uint8_t *>(s.data()), s.size(), t);
        })
        .def("to_host", [](World &w, int i, double t) {
            std::vector<uint8_t> out;
            w.link(i).to_host(t, out);
            return as_bytes(out);
        })
        .def("exchange", [](World &w, py::list inbound, double t) {
            // inbound: [(robot index, bytes from the host)]; returns [(robot index, bytes due
            // to the host by t)] for every robot that has some: one call per chunk for all robots.
            for (auto item : inbound) {
                py::tuple p = item.cast<py::tuple>();
                std::string s = p[1].cast<py::bytes>();
                w.link(p[0].cast<int>()).from_host(reinterpret_cast<const uint8_t *>(s.data()), s.size(), t);
            }
            py::list out;
            std::vector<uint8_t> buf;
            for (int i = 0; i < w.size(); i++) {
                w.link(i).to_host(t, buf);
                if (!buf.empty())
                    out.append(py::make_tuple(i, as_bytes(buf)));
            }
            return out;
        })
        .def("link_clear", [](World &w, int i) { w.link(i).clear(); })
        .def("set_faults", [](World &w, int i, double corrupt, double drop, double latency_ms,
                              const std::string &direction, bool frozen) {
            if (direction != "tx" && direction != "rx" && direction != "both")
                throw py::value_error("direction: one of tx, rx, both");
            Faults &f = w.link(i).faults;
            f.corrupt_rate = corrupt; f.drop_rate = drop; f.latency_ms = latency_ms;
            f.rx = direction != "tx"; f.tx = direction != "rx"; f.frozen = frozen;
        })
        .def("set_radio", [](World &w, int i, double throughput, double latency_ms, double jitter_ms,
                             int packet_bytes, double buffer_bytes) {
            // throughput <= 0 or inf: no radio (the ideal wire).
            Link &l = w.link(i);
            const bool on = throughput > 0 && std::isfinite(throughput);
            if (on && (packet_bytes < 1 || !(buffer_bytes >= 1) || latency_ms < 0 || jitter_ms < 0))
                throw py::value_error("radio: packet_bytes >= 1, buffer_bytes >= 1, latency and jitter >= 0");
            for (Radio *r : {&l.radio_rx, &l.radio_tx}) {
                r->enabled = on;
                r->throughput = throughput;
                r->latency = latency_ms / 1000.0;
                r->jitter = jitter_ms / 1000.0;
                r->packet_bytes = packet_bytes;
                r->buffer_bytes = buffer_bytes;
                r->clear();
            }
        })
        .def("link_stats", [](World &w, int i) {
            const LinkStats &s = w.link(i).stats;
            py::dict d;
            d["to_robot"] = s.to_robot; d["to_host"] = s.to_host;
            d["corrupted"] = s.corrupted; d["dropped"] = s.dropped;
            return d;
        })
        .def("in_bootloader", [](World &w, int i) { return w.mode(i) == Mode::Boot; })
        .def("enter_bootloader", &World::enter_bootloader)
        .def("firmware_booted", &World::firmware_booted)
        .def("take_boot_rx", [](World &w, int i) { return as_bytes(w.take_boot_rx(i)); })
        .def("push_boot_tx", [](World &w, int i, py::bytes data) {
            std::string s = data;
            w.push_boot_tx(i, reinterpret_cast<const uint8_t *>(s.data()), s.size());
        })
        .def("frames", &World::frames)
        .def("set_camera_orientation", &World::set_camera_orientation)
        .def("set_ir_stuck", &World::set_ir_stuck)
        .def("set_ir_offsets", &World::set_ir_offsets)
        .def("set_camera_dead", &World::set_camera_dead)
        .def("advance", &World::advance, "Move robot i by (fractional) wheel steps (batch).")
        .def("drive", [](World &w, py::sequence speeds, double dt, int substeps) {
            // speeds: (left, right) steps/s per robot, held for substeps x dt; returns the
            // distance each wheel covered (cm) per robot, as [(left, right)].
            const int n = w.size();
            if (static_cast<int>(py::len(speeds)) != n)
                throw py::value_error("drive: one (left, right) pair per robot");
            std::vector<std::pair<double, double>> sp(n);
            for (int k = 0; k < n; k++) {
                py::sequence p = speeds[k];
                sp[k] = {p[0].cast<double>(), p[1].cast<double>()};
            }
            std::vector<std::pair<double, double>> dist(n, {0.0, 0.0});
            for (int s = 0; s < substeps; s++) {
                for (int k = 0; k < n; k++) {
                    const double sl = sp[k].first * dt, sr = sp[k].second * dt;
                    w.advance(k, sl, sr);
                    dist[k].first += sl * kCmPerStep;
                    dist[k].second += sr * kCmPerStep;
                }
                w.resolve();
            }
            return dist;
        })
        .def("resolve", &World::resolve)
        .def("ir", [](World &w, int i, bool noise) {
            const IrReading r = w.ir(i, noise);
            py::list out;
            for (int s = 0; s < 8; s++)
                out.append(py::make_tuple(r.ambient[s], r.reflected[s]));
            return out;
        }, py::arg("i"), py::arg("noise") = true)
        .def("render_wire", [](World &w, int i, int mode, bool noise) {
            std::vector<uint8_t> rgb;
            w.render(i, {40, 40, 8, -1, -1}, noise, rgb);
            std::vector<uint8_t> out(rgb.size() / 3 * (mode ? 2 : 1));
            Camera::to_wire(rgb, mode, out.data(), out.size());
            return as_bytes(out);
        }, "The default 40x40 window as the firmware sends it: grey (mode 0) or RGB565 big-endian (1).",
           py::arg("i"), py::arg("mode") = 1, py::arg("noise") = true)
        .def("render", [](World &w, int i, int width, int height, int zoom, int x0, int y0, bool noise) {
            if (width < 1 || height < 1 || width > 640 || height > 480)
                throw py::value_error("render: window must fit the 640 x 480 sensor");
            std::vector<uint8_t> rgb;
            w.render(i, {width, height, zoom, x0, y0}, noise, rgb);
            py::array_t<uint8_t> a({height, width, 3});
            std::copy(rgb.begin(), rgb.end(), a.mutable_data());
            return a;
        }, py::arg("i"), py::arg("width") = 40, py::arg("height") = 40, py::arg("zoom") = 8,
           py::arg("x0") = -1, py::arg("y0") = -1, py::arg("noise") = true);
}
