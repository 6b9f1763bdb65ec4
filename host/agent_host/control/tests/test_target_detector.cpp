// Camera target detection on synthetic 40x40 renders with known range and bearing. The render
// uses the camera the thesis calibrated (Appendix C): apparent width from the range polynomial,
// image position from the lateral model, anti-aliased edges, background and clutter.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <random>

#include "agent_host/control/target_detector.hpp"

using namespace agent_host::control;

namespace {
// Column of a clutter speck, on the side away from the target.
int c_speck(double centre) { return centre < 20 ? 33 : 3; }

// Width (px) of a target whose surface is `range` cm away: decreasing root of the polynomial.
double width_for_range(double range) {
  const double a = 0.1133, b = -7.9037, c = 177.9 - range;
  return (-b - std::sqrt(b * b - 4 * a * c)) / (2 * a);
}

// Renders an upright RGB image: wall above, floor below, a dark target, optional clutter.
cv::Mat render(double range, double bearing, bool clutter, std::mt19937& rng) {
  const double w = width_for_range(range);
  const double lateral = range * std::tan(bearing);
  const double centre = 19.0 - lateral / (0.0113 * range + 0.0157);  // 0-based column
  const double h = std::min(1.2 * w, 30.0);
  const double left = centre + 0.5 - w / 2, top = 20.0 - h / 2;
  std::normal_distribution<double> noise(0.0, 4.0);
  cv::Mat img(40, 40, CV_8UC3);
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 40; ++c) {
      const double cover_c = std::clamp(std::min(c + 1.0, left + w) - std::max(c + 0.0, left), 0.0, 1.0);
      const double cover_r = std::clamp(std::min(r + 1.0, top + h) - std::max(r + 0.0, top), 0.0, 1.0);
      const double f = cover_c * cover_r;
      const double bg = r < 18 ? 200.0 : 140.0;
      const double v = std::clamp(bg * (1 - f) + 15.0 * f + noise(rng), 0.0, 255.0);
      img.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(v * 0.9), cv::saturate_cast<uchar>(v),
                                          cv::saturate_cast<uchar>(v * 1.1));
    }
  if (clutter) {
    const int side = c_speck(centre) < 20 ? 0 : 28;
    img(cv::Rect(side, 0, 12, 3)).setTo(cv::Scalar(10, 10, 10));  // dark object cut by the border
    img(cv::Rect(c_speck(centre), 36, 3, 3)).setTo(cv::Scalar(5, 5, 5));  // small dark speck
  }
  return img;
}
}  // namespace

TEST(TargetDetector, RangeAndBearingOnRenders) {
  std::mt19937 rng(42);
  int n = 0;
  for (double range = 48; range <= 100; range += 6)
    for (double frac : {-0.9, -0.4, 0.0, 0.5, 0.9}) {
      // keep the whole target in view: |offset| + w/2 below the half width, with a margin
      const double max_off = 19.0 - width_for_range(range) / 2 - 1.5;
      const double bearing = frac * std::atan(max_off * (0.0113 + 0.0157 / range));
      const cv::Mat img = render(range, bearing, n % 2 == 0, rng);
      const DetectionResult res = detect_targets(img);
      ASSERT_EQ(res.error, "");
      ASSERT_EQ(res.targets.size(), 1u) << "range " << range << " bearing " << bearing;
      const TargetDetection& d = res.targets[0];
      EXPECT_NEAR(d.range_cm, range, 0.1 * range);
      EXPECT_NEAR(d.bearing, bearing, 0.02);
      EXPECT_DOUBLE_EQ(d.centre_range_cm, d.range_cm + 6.0);
      ++n;
    }
  EXPECT_EQ(n, 45);
}

TEST(TargetDetector, TransposedThesisOrientation) {
  std::mt19937 rng(1);
  const cv::Mat img = render(70, 0.1, false, rng);
  DetectorParams p;
  p.horizontal = ImageHorizontal::kRows;
  const DetectionResult res = detect_targets(img.t(), p);
  ASSERT_EQ(res.targets.size(), 1u);
  EXPECT_NEAR(res.targets[0].range_cm, 70, 7);
  EXPECT_NEAR(res.targets[0].bearing, 0.1, 0.02);
}

TEST(TargetDetector, FiltersBorderSmallAndNarrowBlobs) {
  cv::Mat img(40, 40, CV_8UC1, cv::Scalar(160));
  img(cv::Rect(0, 10, 15, 15)).setTo(0);   // touches the border: cleared
  img(cv::Rect(20, 5, 5, 5)).setTo(0);     // 25 px: below 100 px
  img(cv::Rect(20, 15, 8, 20)).setTo(0);   // 160 px but only 8 px wide
  img.at<uchar>(25, 23) = 255;             // bright speck inside: removed, blob stays solid
  const DetectionResult res = detect_targets(img);
  EXPECT_EQ(res.blobs, 1);
  EXPECT_TRUE(res.targets.empty());
}

TEST(TargetDetector, TargetCentreInArenaFrame) {
  TargetDetection d;
  d.bearing = 0.2;
  d.centre_range_cm = 56.0;
  const Vec2 c = target_centre(Pose2{10, 20, 0.5}, d);
  EXPECT_NEAR(c.x, 10 + 56 * std::cos(0.7), 1e-12);
  EXPECT_NEAR(c.z, 20 + 56 * std::sin(0.7), 1e-12);
}

TEST(TargetDetector, RefusesUnusableImages) {
  EXPECT_NE(detect_targets(cv::Mat()).error, "");
  EXPECT_NE(detect_targets(cv::Mat(40, 40, CV_32FC1, cv::Scalar(0))).error, "");
  DetectorParams p;
  p.grey_threshold = 2;
  EXPECT_NE(detect_targets(cv::Mat(40, 40, CV_8UC1, cv::Scalar(0)), p).error, "");
}
