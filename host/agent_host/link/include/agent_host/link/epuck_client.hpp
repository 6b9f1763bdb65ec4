// e-puck client over one serial port: identification, per-step sensor poll with wheel speeds
// in one binary batch, camera set-up and image fetch in strips, resynchronisation, stop.
// Works with our firmware and with stock GCtronic / Webots / BTcom firmware.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "agent_host/link/serial_port.hpp"
#include "agent_host/link/step_counter.hpp"
#include "mas_protocol/serial.hpp"
#include "mas_protocol/serial_stream.hpp"

namespace agent::link {

struct WheelSpeeds {
  int16_t left = 0, right = 0;  // steps/s, clamped to [-1000, 1000] before sending
};

// One sensor sample: proximity and the step counters, unwrapped to 64 bits.
struct Sample {
  std::array<int16_t, 8> prox{};      // calibrated IR, ps0..ps7 (0..4095 on our firmware)
  int64_t steps_left = 0;             // steps since the link first connected, signed
  int64_t steps_right = 0;
  Clock::time_point time;             // when the reply arrived
  // Streaming: when the robot sampled it, on the host's clock, as far as the host can tell
  // (sensor packets leave the robot exactly one period apart: the fastest packet since the
  // stream started sets the offset, so this misses that packet's own transit, a few ms).
  // Equals `time` when polling.
  Clock::time_point sampled;
};

// Link error counters (monotone; reported in telemetry as their sum).
struct LinkCounters {
  uint64_t polls = 0;         // good sensor replies
  uint64_t timeouts = 0;      // a reply did not arrive in time
  uint64_t garbage = 0;       // unexpected or implausible bytes (each event, not each byte)
  uint64_t garbage_bytes = 0; // bytes discarded while resynchronising
  uint64_t resyncs = 0;       // drain + leave-binary sequences sent
  uint64_t hangups = 0;       // the device went away
  uint64_t reconnects = 0;    // successful connects after the first
  uint64_t images = 0;        // complete images received
  uint64_t bad_images = 0;    // strips rejected (size/header), image dropped
  uint64_t packets = 0;       // streaming packets received
  uint64_t bad_packets = 0;   // streaming packets refused (CRC) or lost (sequence gaps)
  uint64_t garbage_streams = 0;  // runs of images that did not match the camera set (see heal_reason)
  uint64_t heals = 0;         // camera / stream / watchdog set up again on an open link
  uint64_t stale_stops = 0;   // zero speeds sent because proximity outlived max_prox_age (or the drive deadline passed)
  uint64_t stop_resends = 0;  // those zero speeds sent again while proximity stayed stale
  uint64_t stale_resumes = 0; // streaming: the step's speeds sent again when a fresh sample came
  uint64_t lease_renewals = 0; // streaming: a lease sent alone (a newer pose moved the deadline between speed commands)
  uint64_t errors() const { return timeouts + garbage + hangups + reconnects + garbage_streams; }
};

struct ClientOptions {
  std::string device;
  // Wall-clock limits. A poll reply is 20 bytes (~2 ms at 115200) plus RFCOMM latency.
  Clock::duration reply_timeout = std::chrono::milliseconds(150);
  Clock::duration line_timeout = std::chrono::milliseconds(400);   // ASCII replies (V, J, I, S)
  // Silence that ends the drain after the resync sequence (serial.md 7 suggests 50 ms; a bit
  // more for RFCOMM latency).
  Clock::duration drain_quiet = std::chrono::milliseconds(60);
  Clock::duration drain_limit = std::chrono::seconds(2);
  bool camera = true;
  mas::serial::CameraConfig camera_config{};  // 40x40 RGB565 zoom 8, centred
  unsigned strip_rows = 0;                    // rows per strip; 0 = whole image if the firmware cannot window
  // Mission seconds per wall second of the robot: a time-scaled HIL stub runs the firmware and
  // paces the pty that much faster. Scales the step-jump plausibility bound and the initial
  // image-strip estimate (timeouts stay wall-clock: they are generous).
  double time_scale = 1.0;
  // Our firmware's command watchdog (stops the motors if no command arrives): period in ms, 0 off.
  uint16_t watchdog_ms = 500;
  // Streaming with our firmware and a watchdog: every command that leaves the motors running
  // also sets the watchdog to the time left until the motors must stop (the newest proximity
  // turning older than max_prox_age, or the caller's drive deadline, whichever comes first;
  // robot ms, at most watchdog_ms), a lease: the robot stops by itself at that moment when
  // nothing newer comes, even if this host is descheduled or its stop is lost or late on the
  // radio (serial.md 5.3). Polling sends the watchdog as set (its getters and strips would
  // each renew a lease).
  bool speed_lease = true;
  // Streaming with our firmware (protocol/serial.md 9): sensor packets per robot second
  // (20..100); 0 polls as with stock firmware.
  unsigned stream_rate_hz = 20;
  // Streaming: the robot's output in bytes per robot second (serial.md 9, -'s' budget), for a
  // radio that drains slower than the UART (Bluetooth SPP ~8000 B/s): at or below the radio's
  // rate nothing queues in it and sensor packets are not delayed behind image chunks. 0: the
  // client measures it. It starts at stream_start_budget_bps and raises the budget by 12 %
  // every half robot second while the link carries what the robot sends (up to the wire); when
  // under 95 % of the bytes arrive over half a second (or two sensor packets in a row come more
  // than 40 ms late while under 97 % arrive), it paces the robot at 95 % of what arrived, at
  // most the ramp's last budget that was carried, and stops raising. Later, when sensor packets
  // come later and later while under 80 % of the bytes arrive (or under 97 % for two seconds),
  // it lowers the budget the same way. 11520 or more: the wire, never changed.
  double stream_budget_bps = 0;
  // The automatic budget's first value, bytes per robot second (11520 or more: start at the
  // wire's pace). The thesis's slowest Bluetooth figure (a 40x40 colour image, 3203 bytes on
  // the wire, in 0.5 s): a radio the thesis saw does not back up before the ramp reaches it,
  // and the ramp's step past it is at most 12 %, found within half a second.
  double stream_start_budget_bps = 6400;
  // Wall-clock bound on the age of the newest proximity sample while the motors run: a wait
  // that outlasts it sends zero speeds (the next poll or speed command starts them again).
  // Zero: no bound. Link sets it from its max_prox_gap.
  Clock::duration max_prox_age{};
  // Images in a row that do not match the camera set up (size, header, a reply that timed out
  // or overran) before the camera, watchdog and stream are set up again (a "garbage stream").
  unsigned garbage_run = 3;
  // What was set on the robot (camera window, watchdog) is sent again this often, and after
  // every resynchronisation: a corrupted host -> robot byte can change it unseen.
  Clock::duration reassert_period = std::chrono::seconds(2);
};

class EpuckClient {
 public:
  explicit EpuckClient(ClientOptions opt);

  // Opens the device, resynchronises, identifies the firmware from V, arms our watchdog when
  // available, configures the camera with J. False on failure (see last_error()).
  bool connect();
  void close();
  bool is_open() const { return port_.is_open(); }

  // One binary batch: D(speeds) N Q 0x00, reply 20 bytes. On a timeout or garbage the sample is
  // dropped, counted, and the link resynchronised; a hang-up closes the port.
  std::optional<Sample> poll(WheelSpeeds cmd);
  // Fetches the next strip of the current image; returns the image once its last strip is in.
  std::optional<mas::serial::Image> fetch_strip();
  // Expected wall time of the next strip / poll: a smoothed mean plus twice the smoothed
  // deviation (as TCP estimates its retransmission timeout), so jitter is planned for. The
  // strip estimate starts from the byte count.
  Clock::duration predicted_strip() const { return strip_time_.predict(); }
  Clock::duration predicted_poll() const { return poll_time_.predict(); }
  // Lowers the deviation part of the strip estimate by a tenth: called when no strip fitted in
  // a step, so one slow strip (a stall) cannot stop images for good (strips that are not tried
  // are not measured). The mean stays: a strip that is slow on average is not retried.
  void relax_strip_estimate() { strip_time_.dev -= strip_time_.dev / 10; }
  // Halves the rows per strip (between images, firmware with windowed J only); false if it
  // cannot. For links whose fixed latency makes even a 5-row strip too long for the gap.
  bool shrink_strips();
  // Smoothed wall time strips actually took since the strip size was set, and how many were
  // measured (the relaxed estimate above is for scheduling, this one is for sizing).
  Clock::duration measured_strip() const { return measured_.mean; }
  unsigned measured_strips() const { return measured_n_; }
  unsigned strips_per_image() const { return strips_; }
  // Forgets the strip measurements (the estimate starts again from the byte count).
  void remeasure_strips() { reset_strip_estimate(); }
  bool image_in_progress() const { return next_strip_ != 0; }
  // Zero speeds (binary D then ASCII S). Best effort: false if the robot did not confirm.
  bool stop();

  // Streaming (our firmware 1.1+): connect() starts it when stream_rate_hz > 0.
  bool streaming() const { return streaming_; }
  // Zero speeds were the last sent (a stop: stale proximity, the drive deadline, or zero
  // commanded through a stop), and when the last stop went out.
  bool motors_stopped() const { return motors_stopped_; }
  Clock::time_point last_stop() const { return last_stop_; }
  // The speeds last written to the robot were not zero: it drives on them (unless the lease or
  // the watchdog stopped it since). False after any stop, resync or zero command.
  bool driving() const { return sent_.left != 0 || sent_.right != 0; }
  const mas::serial::stream::Info& stream_info() const { return info_; }
  // Sends the speeds (a binary setter, no reply), then takes every packet that has arrived,
  // waiting until `until` (wall clock) for more. Returns the newest sensor sample that arrived
  // in this call; a completed camera frame goes to *image. False when the link failed (hang-up,
  // the stream stopped); a quiet call is not a failure (see stream_silence()).
  bool stream_io(WheelSpeeds cmd, Clock::time_point until, std::optional<Sample>* sample,
                 std::optional<mas::serial::Image>* image, bool send_speeds = true);
  // Largest wall time between two consecutive sensor packets.
  Clock::duration stream_worst_gap() const { return stream_gap_; }
  // Wall time since the last sensor packet.
  Clock::duration stream_silence() const { return Clock::now() - last_packet_; }
  // Why the camera does not run although it was asked for (empty when it runs).
  const std::string& camera_off_reason() const { return camera_off_; }
  // The stream's byte budget in effect, bytes per robot second (0: the wire; also for a
  // firmware that takes no budget), how often the client lowered it, and why the last time.
  double stream_budget() const { return budget_ * mas::serial::stream::kBudgetUnit; }
  bool stream_paced() const { return info_.budget.has_value(); }
  unsigned budget_changes() const { return budget_changes_; }
  unsigned budget_raises() const { return budget_raises_; }  // the start's ramp toward the wire
  bool budget_ramping() const { return ramping_; }
  const std::string& budget_reason() const { return budget_reason_; }
  // How much later than the fastest sensor packet since the stream started the newest one
  // arrived, on the robot's clock (from the packets' period), wall time: the robot-side age of
  // the newest proximity on arrival, less the fastest packet's own transit.
  Clock::duration stream_excess() const { return excess_; }

  // Sends the resynchronisation sequence: drain, 0x00 x5 (ends any binary batch, covers a
  // pending argument), '\r' (ends any ASCII line), stop stream, zero speeds, drain again.
  void resync();
  std::size_t drain(Clock::duration quiet, Clock::duration limit);  // resends stale stops
  // Sets up again what connect() set (watchdog, camera window checked with I, stream) on the
  // open link, after a resync; counted in heals, `why` kept as heal_reason(). False (port
  // closed) when the robot does not take it: the caller reconnects.
  bool reestablish(const std::string& why);
  // True when the client found the robot's camera or stream state differs from what it set
  // (streaming: an info packet or frames that do not match): the caller calls reestablish().
  bool heal_due() const { return !heal_due_.empty(); }
  // Ask for the set-up again on the open link (Link::heal_if_due does it), unless one is due.
  void request_heal(const std::string& why) {
    if (heal_due_.empty()) heal_due_ = why;
  }
  const std::string& heal_due_reason() const { return heal_due_; }
  const std::string& heal_reason() const { return heal_reason_; }
  // Sends zero speeds now (binary, no reply) if the newest proximity is older than
  // max_prox_age, or the drive deadline passed, and the motors were not stopped since; true if
  // it sent them.
  bool stop_if_stale();
  // The caller's own bound on driving (the agent host's pose age): from `t` on, every wait of
  // the link stops the motors as for stale proximity, and streamed speeds stay zero. nullopt:
  // none (the speeds are zero, or nothing bounds them).
  void set_drive_deadline(std::optional<Clock::time_point> t) { drive_deadline_ = t; }
  // Zero speeds now (binary, no reply), prefixed so a batch or line that lost bytes cannot
  // swallow them. False if it could not be written.
  bool write_stop();
  // When the robot stops by itself if no command comes (the last lease sent: its send time
  // plus the lease, wall clock; the command's transit to the robot comes on top). nullopt: no
  // lease runs (not streaming, stopped, stock firmware, or speed_lease off).
  std::optional<Clock::time_point> lease_end() const { return motors_stopped_ ? std::nullopt : lease_end_; }
  // Shortest wall round trip of an ASCII command and its reply seen on this link: an upper
  // bound on a command's transit to the robot (zero before the first).
  Clock::duration shortest_round_trip() const { return rtt_min_ ? *rtt_min_ : Clock::duration::zero(); }

  const mas::serial::FirmwareInfo& firmware() const { return fw_; }
  const LinkCounters& counters() const { return counters_; }
  const std::string& last_error() const { return error_; }
  std::optional<Sample> last_sample() const { return last_; }

 private:
  bool identify();
  bool setup();  // watchdog, camera, stream: what connect() and reestablish() set
  bool configure_camera();
  Clock::time_point guarded(Clock::time_point deadline) const;  // earlier when a stop is due
  void fresh_sample(Clock::time_point t);
  void bad_image(const std::string& why);
  void good_image() { bad_run_ = 0; }
  void reassert_timer();  // sets the two flags below when reassert_period has passed
  bool stream_matches(const mas::serial::stream::Info& i) const;
  bool ascii(const mas::serial::AsciiCommand& cmd, std::string* reply);
  bool transact(const mas::serial::Bytes& req, uint8_t* reply, std::size_t n);
  bool window_strip(unsigned strip);
  void on_hangup(Io st);
  bool plausible(const mas::serial::BinReply& r, Clock::time_point t) const;
  bool start_stream();
  void take_packet(const mas::serial::stream::Packet& p, std::optional<Sample>* sample,
                   std::optional<mas::serial::Image>* image);
  Clock::time_point robot_clock(Clock::time_point arrival);  // a sensor packet's sampling time
  void check_pace(Clock::time_point now);  // auto budget: lower it when the radio backs up
  // Speeds carry leases: streaming with our firmware's watchdog and speed_lease on.
  bool lease_mode() const;
  // Streaming: adds the lease (the watchdog set to the time left to stop_deadline()) to a
  // request that leaves the motors running; false if the deadline has passed (send zero).
  bool add_lease(mas::serial::BinRequest& req);
  bool renew_lease();  // false when the link failed
  // A lease runs and a fresher sensor packet or pose moved the deadline past its end.
  bool lease_outdated() const;
  std::optional<Clock::time_point> lease_end_;
  WheelSpeeds sent_{};  // the speeds last written (zero after a stop)
  Clock::time_point lease_renew_at_{};
  std::optional<Clock::duration> rtt_min_;

  ClientOptions opt_;
  SerialPort port_;
  mas::serial::FirmwareInfo fw_;
  LinkCounters counters_;
  std::string error_;
  bool connected_once_ = false;
  StepCounter left_, right_;
  std::optional<Sample> last_;
  // Image assembly.
  unsigned strips_ = 1, next_strip_ = 0, rows_ = 0;
  mas::serial::Image partial_;
  mas::serial::CameraConfig window_{};  // the J setting currently active on the robot
  struct Estimate {
    Clock::duration mean{}, dev{};
    void add(Clock::duration sample);
    Clock::duration predict() const { return mean + 2 * dev; }
  };
  Estimate strip_time_, poll_time_;
  Estimate measured_;
  unsigned measured_n_ = 0;
  void reset_strip_estimate();
  // Streaming.
  bool streaming_ = false;
  mas::serial::stream::Info info_{};
  mas::serial::stream::Receiver rx_;
  mas::serial::stream::FrameAssembler frames_;
  Clock::time_point last_packet_{};
  Clock::duration stream_gap_{};
  std::string camera_off_;
  // Byte budget (serial.md 9): in effect (100 B/s units, 0 the wire) and the automatic pacing.
  uint8_t budget_ = 0;
  bool budget_auto_ = true;
  unsigned budget_changes_ = 0, budget_raises_ = 0;
  bool ramping_ = false;  // the start: raising the budget while the link carries it
  unsigned ramp_late_ = 0;  // sensor packets in a row over 40 ms late while ramping
  uint8_t ramp_ok_ = 0;     // the ramp's last budget the link carried on time (0: none yet)
  std::string budget_reason_;
  // Robot clock from the sensor packets: n-th packet since the stream (re)started, and the
  // smallest arrival - n x period seen (the fastest packet's transit).
  uint64_t sensor_n_ = 0;
  std::optional<Clock::time_point> clock_base_, clock_prev_;  // this and the last 2 s of packets
  Clock::duration excess_{};
  unsigned late_run_ = 0;              // sensor packets in a row later than the bound
  Clock::time_point window_start_{};   // bytes received since then, for the arrival rate
  uint64_t window_bytes_ = 0;
  Clock::duration window_gap_{};       // longest wait between two sensor packets in the window
  uint64_t window_bad_ = 0;            // counters_.bad_packets when the window started
  std::optional<Clock::time_point> last_sensor_;
  uint8_t budget_final_ = 0, budget_drain_ = 0;  // a lowering in progress: drain first
  std::vector<uint8_t> budgets_in_flight_;        // sent before the newest, whose info may still come
  std::optional<Clock::time_point> drain_until_;
  Clock::time_point hold_until_{};     // no new lowering before (the radio is still draining)
  bool send_budget(uint8_t b);
  // carried (100 B/s units, 0: none): a budget the link was seen to carry, the highest it ends at
  void lower_budget(Clock::time_point now, double arriving, double pace, double excess_s, uint8_t carried = 0);
  void reset_window(Clock::time_point now);
  // Self-healing: what was set may have been changed by a corrupted byte.
  bool rearm_watchdog_ = false, recheck_window_ = false;  // send them again (after a resync)
  Clock::time_point reassert_at_{};
  mas::serial::stream::Info stream_set_{};  // the stream as it started (checked on every info)
  unsigned frame_mismatch_heals_ = 0;
  uint64_t gaps_at_frame_ = 0;     // bad_packets when the last frame completed or was dropped
  uint64_t misfit_frames_ = 0;     // streamed frames of another shape than set up
  unsigned bad_run_ = 0;           // images in a row that did not match the set-up
  std::string heal_due_, heal_reason_;
  Clock::time_point last_heal_{};
  std::optional<Clock::time_point> stop_at_;  // proximity too old from then on
  bool motors_stopped_ = true;     // no speed sent since the last stop
  Clock::time_point last_stop_{};  // when the last stop was sent (resent while proximity is stale)
  WheelSpeeds step_cmd_{};         // streaming: this step's speeds (resumed after a stale stop)
  std::optional<Clock::time_point> drive_deadline_;  // the caller's: stop the motors from then on
  std::optional<Clock::time_point> stop_deadline() const;
  Clock::duration stop_resend() const;
};

}  // namespace agent::link
