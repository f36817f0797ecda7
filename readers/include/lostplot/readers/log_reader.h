// Reading velocity from flight and robot logs: PX4 ULog, ArduPilot DataFlash,
// ROS 1 bags, ROS 2 bags (MCAP, sqlite3 and the bag folder), EuRoC and
// OpenVINS ground truth, VINS-Mono output, TUM trajectories and the
// velocity-stream CSV.
//
// Every reader first turns a file into a LogContents: the list of its
// topics (or message types), each a Series with its count, time span and,
// for the types lostplot understands, the decoded velocity, pose or attitude
// samples. SelectVelocity() then picks one Series (the default of DESIGN.md
// and issue 5, or --topic / --instance) and brings its velocity into the body
// frame:
//   - body-frame velocity (ROS Odometry twist, PX4 odometry in BODY_FRD) is
//     taken as it is;
//   - world-frame velocity (NED or ENU) is rotated with the attitude logged
//     beside it, v_body = R(world_q_body)^T v_world, with the attitude sample
//     nearest in time when it comes from another topic;
//   - world-frame velocity without attitude is refused unless the caller
//     accepts the world frame (--frame world), which adds a warning note;
//   - poses are differentiated only when asked (--from-poses).
// Times are the log's own clock in seconds (ULog and DataFlash: time since
// boot; ROS: the header stamp, else the record time; CSV: its time column).
//
// Library code here never prints and never exits: errors come back as a
// Status naming the file, the offset or record and what was expected, and
// anything the user should know (rotations made, records skipped) comes
// back as notes. Nothing here is thread-unsafe beyond the objects passed in.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::readers {

// The formats that DetectFormat() recognises.
enum class LogFormat {
  kUnknown,
  kStreamCsv,    // lostplot's velocity-stream CSV (t, vx, vy, vz).
  kULog,         // PX4 ULog (.ulg).
  kDataFlash,    // ArduPilot DataFlash (.bin).
  kRos1Bag,      // ROS 1 bag, format 2.0 (.bag).
  kMcap,         // MCAP (.mcap), as ROS 2 writes it.
  kRos2Db3,      // ROS 2 sqlite3 bag file (.db3).
  kRos2BagDir,   // ROS 2 bag folder with metadata.yaml.
  kEurocCsv,     // EuRoC state_groundtruth_estimate0 CSV.
  kOpenVinsCsv,  // OpenVINS ground-truth CSV (#time(ns),px,...,vz,...).
  kVinsMonoCsv,  // VINS-Mono output CSV without header (t_ns,p,q,v,).
  kTumTrajectory,  // TUM trajectory text (t x y z qx qy qz qw), poses only.
};

// A short lower-case name of `format` ("ulog", "mcap", ...).
const char* FormatName(LogFormat format);

// What a Series holds, as far as lostplot is concerned.
enum class SeriesKind {
  kOther,          // Not usable by lostplot (counted and listed only).
  kVelocityBody,   // Velocity already in the body frame.
  kVelocityWorld,  // Velocity in a world frame (NED or ENU).
  kPose,           // Position and orientation only (needs --from-poses).
  kAttitude,       // Orientation only; used to rotate world velocity.
  kImu,            // Specific force and angular rate (the IMU channel).
};

// Unit quaternion w, x, y, z that rotates body-frame vectors into the world
// frame (world_q_body): v_world = R(q) v_body.
using Quaternion = std::array<double, 4>;
using Vector3 = std::array<double, 3>;

// One topic, message type or instance of a log, with its decoded samples.
struct Series {
  // The name to pass as --topic (ROS topic, ULog message name, DataFlash
  // message name).
  std::string topic;
  // The message type (ROS type name, ULog format name, DataFlash format).
  std::string type;
  // The instance (ULog multi_id, DataFlash core C); -1 when the topic has
  // no instances.
  int instance = -1;
  // Number of messages of the topic in the log, decoded or not.
  std::uint64_t count = 0;
  // Time of the first and last message, s on the log's clock (NaN if none).
  double first_t_s = 0.0;
  double last_t_s = 0.0;
  SeriesKind kind = SeriesKind::kOther;
  // The world frame's name for kVelocityWorld, kPose and kAttitude ("NED",
  // "ENU", "world"); for kVelocityBody the frame the velocity is in.
  std::string frame;
  // How the velocity was brought to the body frame, said by the reader (for
  // example "velocity_frame BODY_FRD"); empty if nothing to say.
  std::string note;
  // Decoded samples (only for usable kinds): times in s, velocity in m/s,
  // position in m and orientation world_q_body. `q` is empty when the
  // series carries no orientation of its own; `p` is empty except for poses.
  std::vector<double> t_s;
  std::vector<Vector3> v_mps;
  std::vector<Quaternion> q;
  std::vector<Vector3> p_m;
  // For kImu: specific force, m/s^2, and angular rate, rad/s, in the body
  // frame `frame` names (one per time in `t_s`).
  std::vector<Vector3> f_mps2;
  std::vector<Vector3> w_rps;
  // For kVelocityWorld without `q`: the topic whose attitude rotates it (for
  // example "vehicle_attitude"); empty if none.
  std::string attitude_topic;
};

// A line of text the log itself holds (ULog logged strings, DataFlash MSG).
struct LogText {
  double t_s = 0.0;
  std::string text;
};

// Everything a reader found in one file.
struct LogContents {
  std::string path;
  LogFormat format = LogFormat::kUnknown;
  std::vector<Series> series;
  std::vector<LogText> texts;
  // Things the reader skipped or repaired (truncated tail, resynchronised
  // bytes, dropouts), each naming the file and offset.
  std::vector<std::string> notes;
  // Returns the series called `topic` with `instance` (any instance when
  // `instance` is -1 and the topic has just one), or nullptr.
  const Series* Find(std::string_view topic, int instance) const;
};

// Which velocity to read and how.
struct ReadOptions {
  // --topic: the topic or message name; empty for the default choice.
  std::string topic;
  // --instance: the instance of a multi-instance topic; -1 for the default
  // (the primary instance, 0).
  int instance = -1;
  // --from-poses: differentiate poses when the source holds no velocity.
  bool from_poses = false;
  // --frame world: accept world-frame velocity when no attitude exists (the
  // result is then NOT body frame, and a note says so).
  bool accept_world_frame = false;
  // --imu-topic: the IMU topic or message for the IMU channel; empty for
  // the default choice, "none" to leave the channel off.
  std::string imu_topic;
  // --imu-instance: the instance of a multi-instance IMU; -1 for the
  // default (the primary instance, 0).
  int imu_instance = -1;
  // --attitude-topic: the attitude (world from body) for the IMU channel;
  // empty for the default (the velocity's own orientation, else the
  // format's attitude topic).
  std::string attitude_topic;
  // Which message kinds to decode (false: only count, for a quick inspect).
  bool decode = true;
  // --max-speed: the physical range of the selected samples; one outside it
  // is an error naming the topic, the sample and the value.
  InputLimits limits;
  // Bytes per read of the readers that read a file in blocks (ULog); 0 for
  // the default (1 MiB). Tests make it small to cut messages everywhere.
  std::size_t block_bytes = 0;
};

// One input, opened once. A regular file or a folder is left to the readers
// to open (they may read it again or seek); anything else (a FIFO, process
// substitution, a terminal, /dev/stdin) is read whole into `data` here, so
// that format detection does not consume it, and parsed from memory.
struct LogInput {
  std::string path;
  LogFormat format = LogFormat::kUnknown;
  // True when `data` holds the input's whole content.
  bool buffered = false;
  std::string data;
};

// Opens `path` as LogInput describes and recognises its format; "-" is
// standard input, read whole like a pipe. Fails when it cannot be opened,
// nothing matches, or the format needs seeking and the input is a pipe
// (sqlite3 .db3).
Status OpenLogInput(const std::string& path, LogInput* input);

// Recognises the format of `path` by its content (magic bytes, CSV header,
// folder with metadata.yaml), with the extension as a hint only. Fails when
// the file cannot be opened or nothing matches.
Status DetectFormat(const std::string& path, LogFormat* format);

// Recognises the format of the bytes `head` (the start of a file whose name
// is `name`). Returns kUnknown when nothing matches.
LogFormat DetectFormatFromBytes(std::string_view head, std::string_view name);

// Reads `path` (of any supported format but the stream CSV) into
// `contents`. With `options.decode` false only counts and times are kept.
Status ReadLog(const std::string& path, const ReadOptions& options,
               LogContents* contents);
// The same for an input opened with OpenLogInput.
Status ReadLog(const LogInput& input, const ReadOptions& options,
               LogContents* contents);

// Parses a log held in memory (every binary format except sqlite3 and the
// bag folder), for tests and fuzzing. `name` is used in messages.
Status ParseLogBuffer(std::string_view data, LogFormat format,
                      const std::string& name, const ReadOptions& options,
                      LogContents* contents);

// Picks the series `options` asks for (or the default one) and fills
// `stream` with body-frame velocity on the log's clock, sorted by time.
// When the log has an IMU and an attitude (SelectImu), the stream also gets
// the IMU channel's columns (detector/IMU_CONSISTENCY.md): qw,qx,qy,qz, the
// attitude world (z up) from body at each velocity stamp, and ax..wz, the
// IMU in the velocity's body frame averaged over each interval
// (ResampleImuToStamps); velocity samples outside the IMU's and the
// attitude's span are then dropped, with a note. Without them the stream is
// as before and a note says why the channel is off; an IMU or attitude
// asked for by name that cannot be used is an error.
// Adds to `notes` what was done (rotations, duplicated stamps dropped,
// world frame accepted). Fails, listing the candidates and the exact
// --topic / --instance flags, when the choice is ambiguous, the topic is
// unknown, empty or of a type without velocity, or attitude is missing.
Status SelectVelocity(const LogContents& contents, const ReadOptions& options,
                      VelocityStream* stream, std::vector<std::string>* notes);

// What the IMU channel of a log would use (SelectImu), for inspect and for
// SelectVelocity. Pointers are into the LogContents it was made from.
struct ImuChoice {
  // Series holding IMU samples (kImu with decoded samples), in log order.
  std::vector<const Series*> imu_candidates;
  // The IMU chosen (null when none) and how it was chosen.
  const Series* imu = nullptr;
  std::string imu_why;
  // The attitude: `attitude_series` is null when the velocity's own
  // orientation is used (`attitude_own` true) or none was found.
  const Series* attitude_series = nullptr;
  bool attitude_own = false;
  std::string attitude_why;
  // Whether the IMU and attitude asked for were named explicitly (then a
  // failure is an error, not a note that the channel is off).
  bool explicit_choice = false;
  // Empty when the channel can be on; else why it is off.
  std::string off_reason;
};

// Chooses the IMU and the attitude for the IMU channel beside `velocity` (a
// series of `contents`): the IMU asked for with --imu-topic / --imu-instance
// (or the default: PX4 sensor_combined, ArduPilot IMU of instance 0, the
// only sensor_msgs/Imu of a bag), and the attitude asked for with
// --attitude-topic (or the velocity's own orientation when its messages
// carry one, else PX4 vehicle_attitude, ArduPilot ATT). Fails only when a
// topic asked for by name is missing or of the wrong kind; otherwise
// `choice->off_reason` says why the channel is off.
Status SelectImu(const LogContents& contents, const ReadOptions& options,
                 const Series& velocity, ImuChoice* choice);

// ReadLog() then SelectVelocity(); the stream CSV is read as it is.
Status ReadVelocity(const std::string& path, const ReadOptions& options,
                    VelocityStream* stream, std::vector<std::string>* notes);
// The same for an input opened with OpenLogInput.
Status ReadVelocity(const LogInput& input, const ReadOptions& options,
                    VelocityStream* stream, std::vector<std::string>* notes);

// Receives StreamVelocity's samples, chunk by chunk; an error stops the
// delivery.
using VelocityChunkSink = std::function<Status(const VelocityStream& chunk)>;

// ReadVelocity in bounded memory (issue 17, readers/STREAMING.md): for a
// regular ULog, DataFlash, ROS 1 bag or MCAP file whose selection needs no
// whole series, the samples ReadVelocity gives go to `sink` in order, in
// chunks of `chunk_samples` (the first at least 2, the last shorter; only
// t_s, v*_mps and source set), and ReadVelocity's notes are appended to
// `notes`. The file is read twice (pass 1 picks the series and decides
// the IMU channel; pass 2 hands on the velocity and its attitude, merged in
// time order), three times where pass 1 finds an IMU and an attitude for
// the default channel (a pass between them summarises their stamps and
// tells whether the channel goes off); memory is the chunks and the
// attitude around them. Otherwise `*whole_reason` says why (other formats,
// pipes, --from-poses, the IMU channel on or named, stamps out of time
// order, any input the selection fails on): then whatever `sink` got is
// void and ReadVelocity gives the result or the error. An error of `sink` is returned after the file is
// read.
Status StreamVelocity(const LogInput& input, const ReadOptions& options,
                      std::size_t chunk_samples, const VelocityChunkSink& sink,
                      std::vector<std::string>* notes, std::string* whole_reason);

// StreamVelocity for a reader that uses the IMU channel's columns or not
// (`imu_columns_used`; the form above: used). A reader that does not (the
// chunks never carry them) may stream a log whose default IMU channel stays
// on: its last pass then checks every IMU and attitude interval as the
// whole path does, in bounded memory, to give that path's notes (the
// channel on, or off on the first failed check).
Status StreamVelocity(const LogInput& input, const ReadOptions& options,
                      std::size_t chunk_samples, bool imu_columns_used,
                      const VelocityChunkSink& sink, std::vector<std::string>* notes,
                      std::string* whole_reason);

// The flags that select `series` on the command line ("--topic X
// --instance N").
std::string SelectionFlags(const Series& series);

// The flags that select `series` as the IMU channel's IMU ("--imu-topic X
// --imu-instance N").
std::string ImuSelectionFlags(const Series& series);

// The flag that selects `series` as the IMU channel's attitude
// ("--attitude-topic X"; its instance is the velocity's).
std::string AttitudeSelectionFlags(const Series& series);

// A human-readable report of `contents` for `lostplot inspect`: format,
// time span, one line per series (type, instance, count, rate, span, what
// lostplot can use it for and the flags to select it), the default choice
// and the log's own text messages when `with_texts` is set.
std::string FormatInspectReport(const LogContents& contents,
                                const ReadOptions& options, bool with_texts);

// The same report as JSON (one object: file, format, series[], default,
// notes[], and texts[] when `with_texts` is set), for scripts.
std::string FormatInspectJson(const LogContents& contents,
                              const ReadOptions& options, bool with_texts);

// `q` divided by its norm (a zero quaternion is returned as it is), so that
// logged float quaternions with rounding stay rotations.
Quaternion Normalised(Quaternion q);

// Rotates `v_world` into the body frame: R(world_q_body)^T v_world.
Vector3 RotateWorldToBody(const Quaternion& world_q_body,
                          const Vector3& v_world);

// The attitude ENU from body of `ned_q_body` (NED from body): the world
// frame turned to z up as the IMU channel wants it, q_enu_ned * ned_q_body,
// normalised. The body frame is unchanged.
Quaternion EnuFromNed(const Quaternion& ned_q_body);

// The quaternion world_q_body of ZYX Euler angles (yaw about z, then pitch
// about y, then roll about x), radians, as ArduPilot and PX4 use them.
Quaternion QuaternionFromEuler(double roll_rad, double pitch_rad,
                               double yaw_rad);

// Which optional decoders this build has ("lz4", "zstd", "bz2", "sqlite3")
// and, for each, whether it is available.
std::vector<std::pair<std::string, bool>> OptionalFeatures();

}  // namespace lostplot::readers
