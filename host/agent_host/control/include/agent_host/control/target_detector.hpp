// Camera target detection (thesis Appendix C): dark blobs in a small camera image, their range
// from the calibrated bounding-box width and their bearing from the centroid.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "agent_host/control/types.hpp"

namespace agent_host::control {

// Which image axis runs across the scene (robot's left to right). Upright images (column 0 at
// the robot's left) use kColumns. The thesis's ePic images were transposed (its code takes the
// bounding-box height and the row centroid): kRows reproduces that on such images.
enum class ImageHorizontal { kColumns = 0, kRows = 1 };

struct DetectorParams {
  double grey_threshold = 0.15;   // 0..1: grey above it is background (im2bw level)
  int min_bright_blob_px = 4;     // bright specks smaller than this are removed (noise in objects)
  int min_dark_blob_px = 100;     // dark blobs smaller than this are dropped (far or noise)
  bool clear_border = true;       // drop blobs touching the image border (partly out of view)
  double min_width_px = 10.0;     // a blob must be wider than this (narrower ranges are poor)
  // range_cm = a w^2 + b w + c (w = horizontal bounding-box extent in px)
  double range_a = 0.1133, range_b = -7.9037, range_c = 177.9;
  // lateral offset cm = (centre_ref - centroid_1based) * (lat_a * range + lat_b)
  double lateral_a = 0.0113, lateral_b = 0.0157;
  double centre_ref = 20.0;       // 1-based pixel position of the optical axis (40 px image)
  double radii_offset_cm = 6.0;   // robot + target radii, added to the range
  ImageHorizontal horizontal = ImageHorizontal::kColumns;
  bool input_bgr = false;         // 3-channel input order: false RGB (as decoded), true BGR
};

std::string validate(const DetectorParams& p);

struct TargetDetection {
  double width_px = 0;       // horizontal bounding-box extent
  double height_px = 0;      // vertical extent
  double centroid_row = 0;   // 0-based pixel coordinates of the blob centroid
  double centroid_col = 0;
  int area_px = 0;
  double range_cm = 0;       // camera to target surface, from the calibration polynomial
  double lateral_cm = 0;     // positive toward the robot's left
  double bearing = 0;        // rad from the camera axis, positive to the left: atan(lat/range)
  double centre_range_cm = 0;  // robot centre to target centre: range + radii offset
};

struct DetectionResult {
  std::vector<TargetDetection> targets;  // blobs that passed every filter and the width test
  int blobs = 0;                         // blobs left after the clean-up, before the width test
  std::string error;                     // non-empty when the image was refused
};

// Input: 8-bit grey (CV_8UC1) or colour (CV_8UC3) image, any size (40 x 40 on the e-puck).
DetectionResult detect_targets(const cv::Mat& image, const DetectorParams& p = {});

// Estimated target centre in the arena frame for a detection seen from `pose`.
Vec2 target_centre(const Pose2& pose, const TargetDetection& d);

}  // namespace agent_host::control
