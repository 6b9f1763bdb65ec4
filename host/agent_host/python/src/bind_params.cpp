// Bindings of the value types, enums and parameter structs (with the thesis's defaults).
#include "agent_host/control/hybrid_controller.hpp"
#include "bindings.hpp"

namespace agent_core {

using namespace agent_host::control;

namespace {
template <class T, std::size_t N>
std::array<T, N> to_array(const std::vector<T>& v, const char* what) {
  if (v.size() != N) throw py::value_error(std::string(what) + " needs " + std::to_string(N) + " values");
  std::array<T, N> a{};
  std::copy(v.begin(), v.end(), a.begin());
  return a;
}
}  // namespace

void bind_params(py::module_& m) {
  py::class_<Vec2>(m, "Vec2", "Planar vector (x, z) in the arena frame.")
      .def(py::init<>())
      .def(py::init([](double x, double z) { return Vec2{x, z}; }), py::arg("x"), py::arg("z"))
      .def_readwrite("x", &Vec2::x)
      .def_readwrite("z", &Vec2::z)
      .def("__iter__", [](const Vec2& v) { return py::iter(py::make_tuple(v.x, v.z)); })
      .def("__repr__", [](const Vec2& v) { return "Vec2(" + std::to_string(v.x) + ", " + std::to_string(v.z) + ")"; });
  py::class_<Pose2>(m, "Pose2", "Pose: x, z in cm; heading in rad from +x toward +z.")
      .def(py::init([](double x, double z, double h) { return Pose2{x, z, h}; }), py::arg("x") = 0.0,
           py::arg("z") = 0.0, py::arg("heading") = 0.0)
      .def_readwrite("x", &Pose2::x)
      .def_readwrite("z", &Pose2::z)
      .def_readwrite("heading", &Pose2::heading)
      .def("__repr__", [](const Pose2& p) {
        return "Pose2(" + std::to_string(p.x) + ", " + std::to_string(p.z) + ", " + std::to_string(p.heading) + ")";
      });
  py::class_<WheelSpeeds>(m, "WheelSpeeds", "Wheel speeds in steps/s (-1000..1000).")
      .def(py::init([](int l, int r) { return clamp_speeds(l, r); }), py::arg("left") = 0, py::arg("right") = 0)
      .def_readonly("left", &WheelSpeeds::left)
      .def_readonly("right", &WheelSpeeds::right)
      .def("__iter__", [](const WheelSpeeds& s) { return py::iter(py::make_tuple(s.left, s.right)); })
      .def("__eq__", [](const WheelSpeeds& a, const WheelSpeeds& b) { return a == b; })
      .def("__repr__", [](const WheelSpeeds& s) {
        return "WheelSpeeds(" + std::to_string(s.left) + ", " + std::to_string(s.right) + ")";
      });
  py::class_<Peer>(m, "Peer", "Another robot: id, pose and charge Q_j.")
      .def(py::init([](int id, Pose2 pose, double charge) { return Peer{id, pose, charge}; }),
           py::arg("robot_id") = 0, py::arg("pose") = Pose2{}, py::arg("charge") = 100.0)
      .def_readwrite("robot_id", &Peer::robot_id)
      .def_readwrite("pose", &Peer::pose)
      .def_readwrite("charge", &Peer::charge);

  py::enum_<ChargeCurve>(m, "ChargeCurve")
      .value("tent", ChargeCurve::kTent)
      .value("quadratic", ChargeCurve::kQuadratic)
      .value("custom", ChargeCurve::kCustom);
  py::enum_<PlannerKernel>(m, "PlannerKernel")
      .value("auto", PlannerKernel::kAuto)
      .value("portable", PlannerKernel::kPortable)
      .value("avx2", PlannerKernel::kAvx2);
  py::enum_<HeadingMode>(m, "HeadingMode")
      .value("bang_bang", HeadingMode::kBangBang)
      .value("proportional", HeadingMode::kProportional);
  py::enum_<BraitenbergInputs>(m, "BraitenbergInputs")
      .value("over_threshold", BraitenbergInputs::kOverThreshold)
      .value("all", BraitenbergInputs::kAll);
  py::enum_<EscapeKind>(m, "EscapeKind")
      .value("wall_follow", EscapeKind::kWallFollow)
      .value("random_walk", EscapeKind::kRandomWalk);
  py::enum_<ImageHorizontal>(m, "ImageHorizontal")
      .value("columns", ImageHorizontal::kColumns)
      .value("rows", ImageHorizontal::kRows);

  py::class_<ChargeParams> cp(m, "ChargeParams", "Cell charge curve (Fig. 10) and visit gating (4-11).");
  kwargs_init(cp);
  cp.def_readwrite("curve", &ChargeParams::curve)
      .def_readwrite("q_max", &ChargeParams::q_max)
      .def_readwrite("visit_gating", &ChargeParams::visit_gating)
      .def_readwrite("custom_table", &ChargeParams::custom_table);

  py::class_<GeodesicParams> gp(m, "GeodesicParams", "Cells pull along paths around known walls (geodesic.hpp).");
  kwargs_init(gp);
  gp.def_readwrite("enabled", &GeodesicParams::enabled)
      .def_readwrite("block_cm", &GeodesicParams::block_cm)
      .def_readwrite("obstacle_p", &GeodesicParams::obstacle_p)
      .def_readwrite("inflate", &GeodesicParams::inflate)
      .def_readwrite("lookahead_cm", &GeodesicParams::lookahead_cm)
      .def_readwrite("peer_share", &GeodesicParams::peer_share)
      .def_readwrite("min_fill", &GeodesicParams::min_fill)
      .def_readwrite("fill_radius", &GeodesicParams::fill_radius)
      .def_readwrite("goal_force", &GeodesicParams::goal_force)
      .def_readwrite("sum_weight", &GeodesicParams::sum_weight)
      .def_readwrite("goal_min_charge", &GeodesicParams::goal_min_charge)
      .def_readwrite("goal_turn_cm", &GeodesicParams::goal_turn_cm)
      .def_readwrite("goal_spread_cm", &GeodesicParams::goal_spread_cm)
      .def_readwrite("switch_cm", &GeodesicParams::switch_cm)
      .def_readwrite("hold_s", &GeodesicParams::hold_s)
      .def_readwrite("release_cm", &GeodesicParams::release_cm)
      .def_readwrite("give_up_s", &GeodesicParams::give_up_s)
      .def_readwrite("give_up_radius_cm", &GeodesicParams::give_up_radius_cm)
      .def_readwrite("ban_s", &GeodesicParams::ban_s)
      .def_readwrite("no_goal_sum", &GeodesicParams::no_goal_sum);

  py::class_<PlannerParams> pp(m, "PlannerParams", "Potential-field planner coefficients (eq. 4-9).");
  kwargs_init(pp);
  pp.def_readwrite("agent_charge", &PlannerParams::agent_charge)
      .def_readwrite("mu1", &PlannerParams::mu1)
      .def_readwrite("mu2", &PlannerParams::mu2)
      .def_readwrite("mu3", &PlannerParams::mu3)
      .def_readwrite("distance_exponent", &PlannerParams::distance_exponent)
      .def_readwrite("min_r2", &PlannerParams::min_r2)
      .def_readwrite("cell_force_clamp", &PlannerParams::cell_force_clamp)
      .def_readwrite("charge", &PlannerParams::charge)
      .def_readwrite("geodesic", &PlannerParams::geodesic)
      .def("validate", [](const PlannerParams& p) { return validate(p); });

  py::class_<BraitenbergParams> bp(m, "BraitenbergParams", "Table 1 weights, base, clamp, thresholds, beta.");
  kwargs_init(bp);
  bp.def_property(
        "weights", [](const BraitenbergParams& p) { return p.weights; },
        [](BraitenbergParams& p, const std::vector<std::vector<double>>& w) {
          if (w.size() != 2) throw py::value_error("weights needs 2 rows (left, right) of 8");
          p.weights = {to_array<double, kNumIr>(w[0], "weights[0]"), to_array<double, kNumIr>(w[1], "weights[1]")};
        })
      .def_property(
          "base", [](const BraitenbergParams& p) { return p.base; },
          [](BraitenbergParams& p, const std::vector<int>& b) {
            const auto a = to_array<int, 2>(b, "base");
            p.base = clamp_speeds(a[0], a[1]);
          })
      .def_readwrite("clamp_min", &BraitenbergParams::clamp_min)
      .def_readwrite("clamp_max", &BraitenbergParams::clamp_max)
      .def_property(
          "thresholds", [](const BraitenbergParams& p) { return p.thresholds; },
          [](BraitenbergParams& p, const std::vector<int>& t) { p.thresholds = to_array<int, kNumIr>(t, "thresholds"); })
      .def_property(
          "beta_cm", [](const BraitenbergParams& p) { return p.beta_cm; },
          [](BraitenbergParams& p, const std::vector<double>& b) { p.beta_cm = to_array<double, kNumIr>(b, "beta_cm"); })
      .def_readwrite("inputs", &BraitenbergParams::inputs);

  py::class_<HeadingControlParams> hp(m, "HeadingControlParams", "Bang-bang (thesis) or proportional.");
  kwargs_init(hp);
  hp.def_readwrite("mode", &HeadingControlParams::mode)
      .def_readwrite("cruise", &HeadingControlParams::cruise)
      .def_readwrite("turn_outer", &HeadingControlParams::turn_outer)
      .def_readwrite("turn_inner", &HeadingControlParams::turn_inner)
      .def_readwrite("spin_above", &HeadingControlParams::spin_above)
      .def_readwrite("spin_speed", &HeadingControlParams::spin_speed)
      .def_readwrite("tolerance", &HeadingControlParams::tolerance)
      .def_readwrite("kp", &HeadingControlParams::kp)
      .def_readwrite("max_turn", &HeadingControlParams::max_turn)
      .def_readwrite("slow_when_off", &HeadingControlParams::slow_when_off)
      .def_readwrite("max_speed", &HeadingControlParams::max_speed);

  py::class_<DetectorParams> dp(m, "DetectorParams", "Camera target detection (Appendix C).");
  kwargs_init(dp);
  dp.def_readwrite("grey_threshold", &DetectorParams::grey_threshold)
      .def_readwrite("min_bright_blob_px", &DetectorParams::min_bright_blob_px)
      .def_readwrite("min_dark_blob_px", &DetectorParams::min_dark_blob_px)
      .def_readwrite("clear_border", &DetectorParams::clear_border)
      .def_readwrite("min_width_px", &DetectorParams::min_width_px)
      .def_readwrite("range_a", &DetectorParams::range_a)
      .def_readwrite("range_b", &DetectorParams::range_b)
      .def_readwrite("range_c", &DetectorParams::range_c)
      .def_readwrite("lateral_a", &DetectorParams::lateral_a)
      .def_readwrite("lateral_b", &DetectorParams::lateral_b)
      .def_readwrite("centre_ref", &DetectorParams::centre_ref)
      .def_readwrite("radii_offset_cm", &DetectorParams::radii_offset_cm)
      .def_readwrite("horizontal", &DetectorParams::horizontal)
      .def_readwrite("input_bgr", &DetectorParams::input_bgr);

  py::class_<StuckParams> sp(m, "StuckParams", "Lack-of-progress windows and thresholds (0 turns a criterion off).");
  kwargs_init(sp);
  sp.def_readwrite("enabled", &StuckParams::enabled)
      .def_readwrite("window_s", &StuckParams::window_s)
      .def_readwrite("min_new_cells", &StuckParams::min_new_cells)
      .def_readwrite("footprint_half_cells", &StuckParams::footprint_half_cells)
      .def_readwrite("displacement_window_s", &StuckParams::displacement_window_s)
      .def_readwrite("min_displacement_cm", &StuckParams::min_displacement_cm)
      .def_readwrite("avoid_window_s", &StuckParams::avoid_window_s)
      .def_readwrite("max_avoid_fraction", &StuckParams::max_avoid_fraction)
      .def_readwrite("avoid_radius_cm", &StuckParams::avoid_radius_cm)
      .def("validate", [](const StuckParams& p) { return validate(p); });

  py::class_<EscapeParams> ep(m, "EscapeParams", "Escape behaviour: wall following or random walk.");
  kwargs_init(ep);
  ep.def_readwrite("kind", &EscapeParams::kind)
      .def_readwrite("speed", &EscapeParams::speed)
      .def_readwrite("min_duration_s", &EscapeParams::min_duration_s)
      .def_readwrite("max_duration_s", &EscapeParams::max_duration_s)
      .def_readwrite("exit_angle", &EscapeParams::exit_angle)
      .def_readwrite("repeat_radius_cm", &EscapeParams::repeat_radius_cm)
      .def_readwrite("follow_low_ratio", &EscapeParams::follow_low_ratio)
      .def_readwrite("follow_high_ratio", &EscapeParams::follow_high_ratio)
      .def_readwrite("seed", &EscapeParams::seed)
      .def("validate", [](const EscapeParams& p) { return validate(p); });

  py::class_<ControllerParams> kp(m, "ControllerParams", "Hybrid controller: all of the above plus safety.");
  kwargs_init(kp);
  kp.def_readwrite("avoidance", &ControllerParams::avoidance)
      .def_readwrite("planner", &ControllerParams::planner)
      .def_readwrite("heading", &ControllerParams::heading)
      .def_readwrite("max_pose_age_s", &ControllerParams::max_pose_age_s)
      .def_readwrite("release_ratio", &ControllerParams::release_ratio)
      .def_readwrite("avoid_hold_steps", &ControllerParams::avoid_hold_steps)
      .def_readwrite("escape_turn_speed", &ControllerParams::escape_turn_speed)
      .def_readwrite("escape_min_diff", &ControllerParams::escape_min_diff)
      .def_readwrite("stuck", &ControllerParams::stuck)
      .def_readwrite("escape", &ControllerParams::escape)
      .def_readwrite("step_period_s", &ControllerParams::step_period_s)
      .def_readwrite("stop_without_map", &ControllerParams::stop_without_map)
      .def_readwrite("grid_rows", &ControllerParams::grid_rows)
      .def_readwrite("grid_cols", &ControllerParams::grid_cols)
      .def_readwrite("grid_cell_cm", &ControllerParams::grid_cell_cm)
      .def("validate", [](const ControllerParams& p) { return validate(p); });

  m.def(
      "controller_preset",
      [](const std::string& name) {
        auto p = controller_preset(name);
        if (!p) {
          std::string names;
          for (const auto& n : controller_preset_names()) names += (names.empty() ? "" : ", ") + n;
          throw py::value_error("unknown controller '" + name + "' (one of " + names + ")");
        }
        return *p;
      },
      py::arg("name"), "Named controller configuration: 'default' (completes) or 'thesis' (Appendix C).");
  m.attr("CONTROLLER_PRESETS") = controller_preset_names();
}

}  // namespace agent_core
