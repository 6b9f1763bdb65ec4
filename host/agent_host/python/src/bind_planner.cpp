// Bindings of the potential-field planner: numpy occupancy/visit planes in, force and heading
// out, the same C++ kernels as the agent host (no Python copy of the formula).
#include "agent_host/control/planner.hpp"
#include "bindings.hpp"

namespace agent_core {

using namespace agent_host::control;

namespace {
void set_map(PotentialPlanner& pl, const py::object& occupancy, const py::object& visits,
             double cell_size, double origin_x, double origin_z, int coverage_count) {
  const auto occ = as_plane(occupancy, "occupancy");
  std::optional<py::array_t<std::uint8_t, py::array::c_style>> vis;
  if (!visits.is_none()) vis = as_plane(visits, "visits");
  const MapView view = map_view(occ, vis ? &*vis : nullptr, cell_size, origin_x, origin_z, coverage_count);
  // The GIL stays held: set_map and plan on one planner must not overlap.
  const std::string err = pl.set_map(view);
  if (!err.empty()) throw py::value_error("map refused: " + err);
}
}  // namespace

void bind_planner(py::module_& m) {
  py::class_<PlannerResult>(m, "PlannerResult", "Force of eq. 4-9 and heading of eq. 4-10.")
      .def_readonly("force", &PlannerResult::force)
      .def_readonly("cell_force", &PlannerResult::cell_force)
      .def_readonly("agent_force", &PlannerResult::agent_force)
      .def_readonly("payload_force", &PlannerResult::payload_force)
      .def_readonly("heading", &PlannerResult::heading)
      .def_readonly("has_force", &PlannerResult::has_force)
      .def_readonly("geodesic", &PlannerResult::geodesic)
      .def_readonly("goal_found", &PlannerResult::goal_found)
      .def_readonly("goal", &PlannerResult::goal);

  py::class_<PotentialPlanner>(m, "PotentialPlanner",
                               "Potential-field planner. set_map() once per new map, plan() per step.")
      .def(py::init([](const PlannerParams& p) {
             if (std::string e = validate(p); !e.empty()) throw py::value_error(e);
             return PotentialPlanner(p);
           }),
           py::arg("params") = PlannerParams{})
      .def_property(
          "params", [](const PotentialPlanner& pl) { return pl.params(); },
          [](PotentialPlanner& pl, const PlannerParams& p) {
            if (std::string e = pl.set_params(p); !e.empty()) throw py::value_error(e);
          })
      .def("set_map", &set_map, py::arg("occupancy"), py::arg("visits") = py::none(),
           py::arg("cell_size") = 1.0, py::arg("origin_x") = 0.0, py::arg("origin_z") = 0.0,
           py::arg("coverage_count") = 0,
           "occupancy: uint8 rows x cols (q = round(p*254)); visits: optional uint8, same shape.")
      .def("plan", &PotentialPlanner::plan, py::arg("pose"), py::arg("peers") = std::vector<Peer>{},
           py::arg("payload_forces") = std::vector<Vec2>{})
      .def_property_readonly("has_map", &PotentialPlanner::has_map)
      .def("charges",
           [](const PotentialPlanner& pl) {
             py::array_t<float> a({pl.rows(), pl.cols()});
             std::copy(pl.charges().begin(), pl.charges().end(), a.mutable_data());
             return a;
           },
           "Copy of the cell charge plane q_j (float32, rows x cols).")
      .def_property("kernel", [](const PotentialPlanner&) { return PlannerKernel::kAuto; },
                    &PotentialPlanner::set_kernel, "Write-only choice of kernel (auto, portable, avx2).")
      .def_property_readonly("active_kernel", &PotentialPlanner::active_kernel);

  m.def("avx2_kernel_available", &avx2_kernel_available);
  m.def("cell_charge", &cell_charge, py::arg("p"), py::arg("params") = ChargeParams{},
        "Charge of one cell at occupancy probability p (no visit gating).");
  m.def("charge_table", &charge_table, py::arg("params") = ChargeParams{},
        "Charge for each quantised occupancy level 0..255.");
  m.def(
      "plan_once",
      [](const py::object& occupancy, const Pose2& pose, const std::vector<Peer>& peers,
         const PlannerParams& params, const py::object& visits, double cell_size, double origin_x,
         double origin_z, int coverage_count) {
        if (std::string e = validate(params); !e.empty()) throw py::value_error(e);
        PotentialPlanner pl(params);
        set_map(pl, occupancy, visits, cell_size, origin_x, origin_z, coverage_count);
        return pl.plan(pose, peers);
      },
      py::arg("occupancy"), py::arg("pose"), py::arg("peers") = std::vector<Peer>{},
      py::arg("params") = PlannerParams{}, py::arg("visits") = py::none(), py::arg("cell_size") = 1.0,
      py::arg("origin_x") = 0.0, py::arg("origin_z") = 0.0, py::arg("coverage_count") = 0,
      "One-shot planner: map, pose, peers -> PlannerResult.");
}

}  // namespace agent_core
