// Camera target detection with OpenCV, following the thesis's MATLAB pipeline (Appendix C):
// im2bw(0.15), bwareaopen(4), invert, bwareaopen(100), imclearborder(8), regionprops.
#include "agent_host/control/target_detector.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace agent_host::control {

namespace {

// Keeps the 8-connected foreground blobs of `bw` (0/255) with at least `min_px` pixels.
void remove_small(cv::Mat& bw, int min_px) {
  if (min_px <= 1) return;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bw, labels, stats, centroids, 8, CV_32S);
  std::vector<unsigned char> keep(static_cast<std::size_t>(n), 0);
  for (int l = 1; l < n; ++l) keep[l] = stats.at<int>(l, cv::CC_STAT_AREA) >= min_px;
  for (int r = 0; r < bw.rows; ++r) {
    const int* lab = labels.ptr<int>(r);
    unsigned char* px = bw.ptr<unsigned char>(r);
    for (int c = 0; c < bw.cols; ++c) px[c] = keep[lab[c]] ? 255 : 0;
  }
}

void clear_border(cv::Mat& bw) {
  cv::Mat labels;
  const int n = cv::connectedComponents(bw, labels, 8, CV_32S);
  std::vector<unsigned char> touch(static_cast<std::size_t>(n), 0);
  for (int c = 0; c < bw.cols; ++c) {
    touch[labels.at<int>(0, c)] = 1;
    touch[labels.at<int>(bw.rows - 1, c)] = 1;
  }
  for (int r = 0; r < bw.rows; ++r) {
    touch[labels.at<int>(r, 0)] = 1;
    touch[labels.at<int>(r, bw.cols - 1)] = 1;
  }
  for (int r = 0; r < bw.rows; ++r) {
    const int* lab = labels.ptr<int>(r);
    unsigned char* px = bw.ptr<unsigned char>(r);
    for (int c = 0; c < bw.cols; ++c)
      if (lab[c] != 0 && touch[lab[c]]) px[c] = 0;
  }
}

}  // namespace

std::string validate(const DetectorParams& p) {
  if (!std::isfinite(p.grey_threshold) || p.grey_threshold < 0 || p.grey_threshold > 1)
    return "grey_threshold must be in [0, 1]";
  if (p.min_bright_blob_px < 0 || p.min_dark_blob_px < 0) return "blob sizes must be >= 0";
  for (double v : {p.min_width_px, p.range_a, p.range_b, p.range_c, p.lateral_a, p.lateral_b,
                   p.centre_ref, p.radii_offset_cm})
    if (!std::isfinite(v)) return "detector coefficients must be finite";
  return {};
}

DetectionResult detect_targets(const cv::Mat& image, const DetectorParams& p) {
  DetectionResult out;
  if (std::string e = validate(p); !e.empty()) {
    out.error = e;
    return out;
  }
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    out.error = "image must be a non-empty 8-bit grey or 3-channel colour image";
    return out;
  }
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, p.input_bgr ? cv::COLOR_BGR2GRAY : cv::COLOR_RGB2GRAY);
  else
    grey = image;
  // im2bw: 1 where the grey level is above the threshold (background), 0 on dark objects.
  cv::Mat bw;
  cv::compare(grey, p.grey_threshold * 255.0, bw, cv::CMP_GT);
  remove_small(bw, p.min_bright_blob_px);
  cv::bitwise_not(bw, bw);  // dark objects become foreground
  remove_small(bw, p.min_dark_blob_px);
  if (p.clear_border) clear_border(bw);

  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bw, labels, stats, centroids, 8, CV_32S);
  out.blobs = n - 1;
  const bool by_cols = p.horizontal == ImageHorizontal::kColumns;
  for (int l = 1; l < n; ++l) {
    TargetDetection d;
    const double w_cols = stats.at<int>(l, cv::CC_STAT_WIDTH);
    const double w_rows = stats.at<int>(l, cv::CC_STAT_HEIGHT);
    d.width_px = by_cols ? w_cols : w_rows;
    d.height_px = by_cols ? w_rows : w_cols;
    d.centroid_col = centroids.at<double>(l, 0);
    d.centroid_row = centroids.at<double>(l, 1);
    d.area_px = stats.at<int>(l, cv::CC_STAT_AREA);
    if (!(d.width_px > p.min_width_px)) continue;
    const double w = d.width_px;
    d.range_cm = p.range_a * w * w + p.range_b * w + p.range_c;
    if (!(d.range_cm > 0)) continue;  // outside the calibration: no usable range
    // The calibration uses MATLAB's 1-based pixel coordinates.
    const double c1 = (by_cols ? d.centroid_col : d.centroid_row) + 1.0;
    d.lateral_cm = (p.centre_ref - c1) * (p.lateral_a * d.range_cm + p.lateral_b);
    d.bearing = std::atan(d.lateral_cm / d.range_cm);
    d.centre_range_cm = d.range_cm + p.radii_offset_cm;
    out.targets.push_back(d);
  }
  return out;
}

Vec2 target_centre(const Pose2& pose, const TargetDetection& d) {
  const double a = pose.heading + d.bearing;
  return {pose.x + d.centre_range_cm * std::cos(a), pose.z + d.centre_range_cm * std::sin(a)};
}

}  // namespace agent_host::control
