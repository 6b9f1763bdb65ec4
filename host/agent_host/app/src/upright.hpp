// upright.hpp: camera images turned upright before detection. Some e-pucks carry the sensor
// turned by 90 degrees; the firmware sends images as the sensor delivers them and reports the
// mounting (firmware hal.h EPK_CAM_*, in the streaming info packet). The detector then measures
// blob width and column centroid on the upright image, which on a turned sensor's raw image are
// the bounding-box height and row centroid the thesis measured.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace agent_host {

// orientation: 0 upright, 1 turned +90 (rotate by -90), 2 turned -90 (rotate by +90), 3 upside
// down; anything else is taken as upright.
inline cv::Mat upright(const cv::Mat& raw, uint8_t orientation) {
  cv::Mat out;
  switch (orientation) {
    case 1: cv::rotate(raw, out, cv::ROTATE_90_CLOCKWISE); return out;
    case 2: cv::rotate(raw, out, cv::ROTATE_90_COUNTERCLOCKWISE); return out;
    case 3: cv::rotate(raw, out, cv::ROTATE_180); return out;
    default: return raw;
  }
}

}  // namespace agent_host
