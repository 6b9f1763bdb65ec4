// agent_core module: Python bindings of the agent host's controller library (agent_control).
#include "bindings.hpp"

namespace agent_core {

py::array_t<std::uint8_t, py::array::c_style> as_plane(const py::object& arr, const char* what) {
  py::array a = py::array::ensure(arr);
  if (!a) throw py::type_error(std::string(what) + " must be a numpy array");
  if (!a.dtype().is(py::dtype::of<std::uint8_t>()))
    throw py::type_error(std::string(what) + " must have dtype uint8 (quantised 0..254), got " +
                         std::string(py::str(a.dtype())));
  if (a.ndim() != 2) throw py::value_error(std::string(what) + " must be 2-D (rows x cols)");
  return py::array_t<std::uint8_t, py::array::c_style>::ensure(a);
}

agent_host::control::MapView map_view(const py::array_t<std::uint8_t, py::array::c_style>& occ,
                                      const py::array_t<std::uint8_t, py::array::c_style>* visits,
                                      double cell_size, double origin_x, double origin_z,
                                      int coverage_count) {
  agent_host::control::MapView v;
  v.rows = static_cast<int>(occ.shape(0));
  v.cols = static_cast<int>(occ.shape(1));
  v.cell_size = cell_size;
  v.origin_x = origin_x;
  v.origin_z = origin_z;
  v.occupancy = occ.data();
  v.coverage_count = coverage_count;
  if (visits != nullptr) {
    if (visits->shape(0) != occ.shape(0) || visits->shape(1) != occ.shape(1))
      throw py::value_error("visits must have the occupancy plane's shape");
    v.visits = visits->data();
  }
  return v;
}

}  // namespace agent_core

PYBIND11_MODULE(agent_core, m) {
  m.doc() =
      "Controller library of the e-puck agent host (C++): potential-field planner, Braitenberg "
      "avoidance, heading control, camera target detection and the hybrid controller. Units: "
      "cm, rad (heading from +x toward +z), wheel speeds in steps/s; see protocol/frames.md.";
  agent_core::bind_params(m);
  agent_core::bind_planner(m);
  agent_core::bind_controller(m);
  agent_core::bind_detector(m);
}
