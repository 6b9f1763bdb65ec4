// Images from a turned sensor come out upright: a mark in the upright image's top-left corner
// is found there whatever the mounting the HIL rendered it with.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "upright.hpp"

namespace {
cv::Mat marked() {  // 4 x 6 (rows x cols) upright image, one bright pixel top-left
  cv::Mat m = cv::Mat::zeros(4, 6, CV_8UC1);
  m.at<uint8_t>(0, 0) = 255;
  return m;
}
}  // namespace

TEST(Upright, EveryMountingComesBackUpright) {
  const cv::Mat up = marked();
  // As each mounting delivers it (numpy's rot90 sense: +90 = counter-clockwise).
  cv::Mat turned90, turned270, turned180;
  cv::rotate(up, turned90, cv::ROTATE_90_COUNTERCLOCKWISE);
  cv::rotate(up, turned270, cv::ROTATE_90_CLOCKWISE);
  cv::rotate(up, turned180, cv::ROTATE_180);
  const std::pair<cv::Mat, uint8_t> cases[] = {{up, 0}, {turned90, 1}, {turned270, 2}, {turned180, 3}};
  for (const auto& [raw, o] : cases) {
    const cv::Mat u = agent_host::upright(raw, o);
    ASSERT_EQ(u.rows, 4) << int(o);
    ASSERT_EQ(u.cols, 6) << int(o);
    EXPECT_EQ(u.at<uint8_t>(0, 0), 255) << int(o);
    EXPECT_EQ(cv::countNonZero(u), 1) << int(o);
  }
  EXPECT_EQ(agent_host::upright(up, 0xff).at<uint8_t>(0, 0), 255);  // unknown: as is
}
