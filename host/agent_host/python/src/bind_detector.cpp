// Bindings of the camera target detector: a numpy image (H x W grey or H x W x 3 RGB, uint8)
// is wrapped as a cv::Mat without copying.
#include "agent_host/control/target_detector.hpp"
#include "bindings.hpp"

namespace agent_core {

using namespace agent_host::control;

void bind_detector(py::module_& m) {
  py::class_<TargetDetection>(m, "TargetDetection", "One dark target: range (cm), bearing (rad, + left).")
      .def(py::init<>())
      .def_readwrite("width_px", &TargetDetection::width_px)
      .def_readwrite("height_px", &TargetDetection::height_px)
      .def_readwrite("centroid_row", &TargetDetection::centroid_row)
      .def_readwrite("centroid_col", &TargetDetection::centroid_col)
      .def_readwrite("area_px", &TargetDetection::area_px)
      .def_readwrite("range_cm", &TargetDetection::range_cm)
      .def_readwrite("lateral_cm", &TargetDetection::lateral_cm)
      .def_readwrite("bearing", &TargetDetection::bearing)
      .def_readwrite("centre_range_cm", &TargetDetection::centre_range_cm);
  py::class_<DetectionResult>(m, "DetectionResult")
      .def_readonly("targets", &DetectionResult::targets)
      .def_readonly("blobs", &DetectionResult::blobs);

  m.def(
      "detect_targets",
      [](const py::object& image, const DetectorParams& params) {
        py::array a = py::array::ensure(image);
        if (!a || !a.dtype().is(py::dtype::of<std::uint8_t>()))
          throw py::type_error("image must be a uint8 numpy array");
        if (a.ndim() != 2 && !(a.ndim() == 3 && a.shape(2) == 3))
          throw py::value_error("image must be H x W (grey) or H x W x 3 (RGB)");
        auto c = py::array_t<std::uint8_t, py::array::c_style>::ensure(a);
        const int type = c.ndim() == 2 ? CV_8UC1 : CV_8UC3;
        const cv::Mat mat(static_cast<int>(c.shape(0)), static_cast<int>(c.shape(1)), type,
                          const_cast<std::uint8_t*>(c.data()));
        DetectionResult r;
        {
          py::gil_scoped_release release;
          r = detect_targets(mat, params);
        }
        if (!r.error.empty()) throw py::value_error(r.error);
        return r;
      },
      py::arg("image"), py::arg("params") = DetectorParams{},
      "Dark-target detection of thesis Appendix C on a small camera image.");
  m.def("target_centre", &target_centre, py::arg("pose"), py::arg("detection"),
        "Estimated target centre (arena frame) of a detection seen from pose.");
}

}  // namespace agent_core
