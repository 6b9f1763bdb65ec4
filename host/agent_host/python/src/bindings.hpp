// Shared pieces of the agent_core bindings: per-area registration functions, keyword
// construction of parameter structs (unknown keys rejected by name) and numpy map views.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "agent_host/control/map_view.hpp"

namespace agent_core {

namespace py = pybind11;

void bind_params(py::module_& m);
void bind_planner(py::module_& m);
void bind_controller(py::module_& m);
void bind_detector(py::module_& m);

// Adds T(**kwargs): every keyword must name an attribute, else TypeError naming it.
template <class T>
void kwargs_init(py::class_<T>& cls) {
  cls.def(py::init([](const py::kwargs& kw) {
            auto obj = std::make_unique<T>();
            py::object self = py::cast(obj.get(), py::return_value_policy::reference);
            for (auto item : kw) {
              const std::string key = py::str(item.first);
              if (key.empty() || key[0] == '_' || !py::hasattr(self, key.c_str()))
                throw py::type_error("unknown parameter '" + key + "' for " +
                                     std::string(py::str(py::type::of(self).attr("__name__"))));
              py::setattr(self, key.c_str(), item.second);
            }
            return obj;
          }),
          "Defaults are the thesis's; keywords override fields (unknown names are refused).");
}

// A uint8 plane checked for dtype and shape; made C-contiguous without copying when it is.
py::array_t<std::uint8_t, py::array::c_style> as_plane(const py::object& arr, const char* what);

// Map view over numpy planes (rows x cols uint8 occupancy, optional visits of the same shape).
// The arrays must stay alive while the view is used.
agent_host::control::MapView map_view(const py::array_t<std::uint8_t, py::array::c_style>& occ,
                                      const py::array_t<std::uint8_t, py::array::c_style>* visits,
                                      double cell_size, double origin_x, double origin_z,
                                      int coverage_count);

}  // namespace agent_core
