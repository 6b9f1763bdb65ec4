// Bindings of Braitenberg avoidance, heading control and the hybrid controller step.
#include "agent_host/control/hybrid_controller.hpp"
#include "bindings.hpp"

namespace agent_core {

using namespace agent_host::control;

namespace {
MapView grid(int rows, int cols, double cell_size, double origin_x, double origin_z) {
  MapView g;
  g.rows = rows;
  g.cols = cols;
  g.cell_size = cell_size;
  g.origin_x = origin_x;
  g.origin_z = origin_z;
  return g;
}
}  // namespace

void bind_controller(py::module_& m) {
  py::class_<ProximityHit>(m, "ProximityHit", "Cell at the end of an IR ray (eq. 2-9, 2-10).")
      .def_readonly("sensor", &ProximityHit::sensor)
      .def_readonly("row", &ProximityHit::row)
      .def_readonly("col", &ProximityHit::col)
      .def_readonly("x", &ProximityHit::x)
      .def_readonly("z", &ProximityHit::z);

  m.def("obstacle_mask", &obstacle_mask, py::arg("ir"), py::arg("params") = BraitenbergParams{},
        py::arg("ratio") = 1.0, "Bit k set when IR k reads above threshold * ratio.");
  m.def("braitenberg_speeds", &braitenberg_speeds, py::arg("ir"), py::arg("params") = BraitenbergParams{},
        py::arg("ratio") = 1.0, "Wheel speeds of Braitenberg avoidance (eq. 2-11, Table 1).");
  m.def(
      "proximity_hits",
      [](const Pose2& pose, unsigned mask, const BraitenbergParams& p, int rows, int cols,
         double cell_size, double origin_x, double origin_z) {
        return proximity_hits(pose, mask, p, grid(rows, cols, cell_size, origin_x, origin_z));
      },
      py::arg("pose"), py::arg("mask"), py::arg("params") = BraitenbergParams{}, py::arg("rows") = 120,
      py::arg("cols") = 240, py::arg("cell_size") = 1.0, py::arg("origin_x") = 0.0, py::arg("origin_z") = 0.0);
  m.def("heading_control", &heading_control, py::arg("theta"), py::arg("phi"),
        py::arg("params") = HeadingControlParams{}, "Wheel speeds turning heading phi toward theta.");
  m.def("heading_error", &heading_error, py::arg("theta"), py::arg("phi"));
  m.def("wrap_angle", &wrap_angle, py::arg("a"));

  py::enum_<Mode>(m, "Mode")
      .value("idle", Mode::kIdle)
      .value("planner", Mode::kPlanner)
      .value("avoid", Mode::kAvoid)
      .value("safety_stop", Mode::kSafetyStop)
      .value("done", Mode::kDone)
      .value("escape", Mode::kEscape);
  py::enum_<LinkState>(m, "LinkState")
      .value("down", LinkState::kDown)
      .value("up", LinkState::kUp)
      .value("reconnecting", LinkState::kReconnecting);
  m.attr("STOP_POSE_STALE") = static_cast<int>(kStopPoseStale);
  m.attr("STOP_LINK_DOWN") = static_cast<int>(kStopLinkDown);
  m.attr("STOP_RUN_COMPLETE") = static_cast<int>(kStopRunComplete);
  m.attr("STOP_NO_MAP") = static_cast<int>(kStopNoMap);

  py::class_<Observation>(m, "Observation", "Bus observation entry: sensor 1 prox, 2 camera.")
      .def_readonly("sensor", &Observation::sensor)
      .def_readonly("index", &Observation::index)
      .def_readonly("x", &Observation::x)
      .def_readonly("z", &Observation::z);
  py::class_<EscapeEvent>(m, "EscapeEvent", "An escape started (start=True) or ended.")
      .def_readonly("start", &EscapeEvent::start)
      .def_readonly("count", &EscapeEvent::count)
      .def_readonly("trigger", &EscapeEvent::trigger)
      .def_readonly("kind", &EscapeEvent::kind)
      .def_readonly("side", &EscapeEvent::side)
      .def_readonly("x", &EscapeEvent::x)
      .def_readonly("z", &EscapeEvent::z)
      .def_readonly("duration_s", &EscapeEvent::duration_s)
      .def_readonly("reason", &EscapeEvent::reason);
  m.attr("STUCK_NO_NEW_CELLS") = static_cast<int>(kStuckNoNewCells);
  m.attr("STUCK_NO_DISPLACEMENT") = static_cast<int>(kStuckNoDisplacement);
  m.attr("STUCK_REPEATED_AVOIDANCE") = static_cast<int>(kStuckRepeatedAvoidance);
  py::class_<ControllerOutputs>(m, "ControllerOutputs")
      .def_readonly("mode", &ControllerOutputs::mode)
      .def_readonly("speeds", &ControllerOutputs::speeds)
      .def_readonly("heading_cmd", &ControllerOutputs::heading_cmd)
      .def_readonly("stop_reason", &ControllerOutputs::stop_reason)
      .def_readonly("obstacle_mask", &ControllerOutputs::obstacle_mask)
      .def_readonly("proximity_hits", &ControllerOutputs::proximity_hits)
      .def_readonly("camera_targets", &ControllerOutputs::camera_targets)
      .def_readonly("observations", &ControllerOutputs::observations)
      .def_readonly("plan", &ControllerOutputs::plan)
      .def_readonly("map_error", &ControllerOutputs::map_error)
      .def_readonly("escape_event", &ControllerOutputs::escape_event);

  py::class_<HybridController>(m, "HybridController", "The thesis's hybrid controller (4.3), one step per call.")
      .def(py::init([](const ControllerParams& p) {
             if (std::string e = validate(p); !e.empty()) throw py::value_error(e);
             return HybridController(p);
           }),
           py::arg("params") = ControllerParams{})
      .def_property(
          "params", [](const HybridController& c) { return c.params(); },
          [](HybridController& c, const ControllerParams& p) {
            if (std::string e = c.set_params(p); !e.empty()) throw py::value_error(e);
          })
      .def(
          "step",
          [](HybridController& c, const IrReadings& ir, const Pose2& pose, double pose_age_s,
             bool pose_valid, const std::vector<Peer>& peers, const py::object& occupancy,
             const py::object& visits, double cell_size, double origin_x, double origin_z,
             int coverage_count, const std::optional<std::vector<TargetDetection>>& detections,
             const std::vector<Vec2>& payload_forces, LinkState link, bool run_complete, double time_s) {
            ControllerInputs in;
            in.ir = ir;
            in.pose = pose;
            in.pose_age_s = pose_age_s;
            in.pose_valid = pose_valid;
            in.peers = peers;
            in.payload_forces = payload_forces;
            in.link = link;
            in.run_complete = run_complete;
            in.time_s = time_s;
            if (detections) in.detections = &*detections;
            std::optional<py::array_t<std::uint8_t, py::array::c_style>> occ, vis;
            MapView view;
            if (!occupancy.is_none()) {
              occ = as_plane(occupancy, "occupancy");
              if (!visits.is_none()) vis = as_plane(visits, "visits");
              view = map_view(*occ, vis ? &*vis : nullptr, cell_size, origin_x, origin_z, coverage_count);
              in.map = &view;
            }
            return c.step(in);  // GIL held: one controller is not stepped from two threads
          },
          py::arg("ir"), py::arg("pose"), py::arg("pose_age_s") = 0.0, py::arg("pose_valid") = true,
          py::arg("peers") = std::vector<Peer>{}, py::arg("occupancy") = py::none(),
          py::arg("visits") = py::none(), py::arg("cell_size") = 1.0, py::arg("origin_x") = 0.0,
          py::arg("origin_z") = 0.0, py::arg("coverage_count") = 0, py::arg("detections") = py::none(),
          py::arg("payload_forces") = std::vector<Vec2>{}, py::arg("link") = LinkState::kUp,
          py::arg("run_complete") = false, py::arg("time_s") = std::numeric_limits<double>::quiet_NaN(),
          "One control step (time_s: mission clock, s; NaN counts steps * params.step_period_s). Pass occupancy (uint8 rows x cols) only when a new map arrived; the "
          "controller keeps the last one.")
      .def_property_readonly("steps", &HybridController::steps)
      .def_property_readonly("done", &HybridController::done)
      .def_property_readonly("escapes", &HybridController::escapes)
      .def_property_readonly("escaping", &HybridController::escaping)
      .def_property_readonly("goals_given_up", &HybridController::goals_given_up)
      .def("reset", &HybridController::reset);
}

}  // namespace agent_core
