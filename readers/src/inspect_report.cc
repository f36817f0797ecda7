// The inspect report of a log (`lostplot inspect`): its topics with their
// counts, rates and spans, what lostplot can use each for, the default
// velocity source, as text or as one JSON object.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "internal.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/base/json_writer.h"
#include "lostplot/base/number_format.h"
#include "lostplot/readers/log_reader.h"

namespace lostplot::readers {

namespace {

const char* KindUse(SeriesKind k) {
  switch (k) {
    case SeriesKind::kVelocityBody: return "velocity (body)";
    case SeriesKind::kVelocityWorld: return "velocity (world)";
    case SeriesKind::kPose: return "poses only (--from-poses)";
    case SeriesKind::kAttitude: return "attitude";
    case SeriesKind::kImu: return "imu";
    case SeriesKind::kOther: return "-";
  }
  return "-";
}

// What inspect says of the IMU channel: the IMU and attitude sources, their
// rates, which are chosen and why, and whether the channel is on.
struct ImuReport {
  bool shown = false;  // Only for logs with an IMU, or when one is asked.
  ImuChoice choice;
  Status status;
  bool on = false;
  std::string why_off;
  double imu_rate_hz = 0.0, attitude_rate_hz = 0.0;
};

ImuReport MakeImuReport(const LogContents& c, const ReadOptions& o) {
  ImuReport r;
  bool any_imu = false;
  for (const Series& s : c.series) any_imu = any_imu || s.kind == SeriesKind::kImu;
  r.shown = any_imu || !o.imu_topic.empty() || !o.attitude_topic.empty();
  if (!r.shown) return r;
  const Series* velocity = nullptr;
  std::string why;
  r.status = internal::ChooseSeries(c, o, &velocity, &why);
  if (!r.status.ok()) {
    r.why_off = "no velocity source";
    return r;
  }
  r.status = SelectImu(c, o, *velocity, &r.choice);
  if (!r.status.ok()) {
    r.why_off = r.status.message();
    return r;
  }
  if (r.choice.imu != nullptr) r.imu_rate_hz = MedianSampleRateHz(r.choice.imu->t_s);
  const Series* att = r.choice.attitude_own ? velocity : r.choice.attitude_series;
  if (att != nullptr) r.attitude_rate_hz = MedianSampleRateHz(att->t_s);
  VelocityStream stream;
  std::vector<std::string> notes;
  const Status selected = SelectVelocity(c, o, &stream, &notes);
  r.on = selected.ok() && HasImuColumns(stream, nullptr);
  if (!r.on) {
    r.why_off = !selected.ok() ? selected.message() : r.choice.off_reason;
    for (const std::string& note : notes) {
      const auto at = note.find("IMU channel off: ");
      if (at != std::string::npos) r.why_off = note.substr(at + 17);
    }
  }
  return r;
}

std::string Pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

}  // namespace

std::string FormatInspectReport(const LogContents& c, const ReadOptions& o,
                                bool with_texts) {
  std::string out = "file: " + c.path + "\nformat: " + FormatName(c.format) + "\n";
  double first = std::numeric_limits<double>::infinity(), last = -first;
  for (const Series& s : c.series) {
    if (s.count > 0 && std::isfinite(s.first_t_s)) {
      first = std::min(first, s.first_t_s);
      last = std::max(last, s.last_t_s);
    }
  }
  if (std::isfinite(first)) {
    out += "time: " + Fixed(first, 3) + " .. " + Fixed(last, 3) + " s (" +
           Fixed(last - first, 3) + " s on the log's clock)\n";
  }
  out += "topics: " + std::to_string(c.series.size()) + "\n";
  std::size_t w_topic = 5, w_type = 4;
  for (const Series& s : c.series) {
    w_topic = std::max(w_topic, s.topic.size());
    w_type = std::max(w_type, std::min<std::size_t>(s.type.size(), 48));
  }
  out += "  " + Pad("topic", w_topic) + "  " + Pad("type", w_type) +
         "  inst   count   rate_hz   first_s     last_s  use\n";
  for (const Series& s : c.series) {
    const double span = s.last_t_s - s.first_t_s;
    const double rate = s.count > 1 && span > 0 ? (s.count - 1) / span : NAN;
    std::string type = s.type.size() > 48 ? s.type.substr(0, 45) + "..." : s.type;
    out += "  " + Pad(s.topic, w_topic) + "  " + Pad(type, w_type) + "  " +
           Pad(s.instance >= 0 ? std::to_string(s.instance) : "-", 4) + " " +
           Pad(std::to_string(s.count), 7) + " " + Pad(Fixed(rate, 1), 9) + " " +
           Pad(Fixed(s.first_t_s, 3), 10) + " " + Pad(Fixed(s.last_t_s, 3), 10) +
           " " + KindUse(s.kind);
    if (s.kind == SeriesKind::kVelocityBody || s.kind == SeriesKind::kVelocityWorld ||
        s.kind == SeriesKind::kPose) {
      out += "  [" + SelectionFlags(s) +
             (s.kind == SeriesKind::kPose ? " --from-poses" : "") + "]";
    }
    if (s.kind == SeriesKind::kImu && !s.t_s.empty()) out += "  [" + ImuSelectionFlags(s) + "]";
    out += "\n";
  }
  // What the readers would choose by default (or why they would not).
  ReadOptions choice = o;
  const Series* chosen = nullptr;
  std::string why;
  const Status status = internal::ChooseSeries(c, choice, &chosen, &why);
  if (status.ok()) {
    out += "velocity source: " + SelectionFlags(*chosen) +
           (choice.from_poses ? " --from-poses" : "") + " (" + chosen->type + ")" +
           (why.empty() ? "" : "; " + why) + "\n";
    VelocityStream stream;
    std::vector<std::string> notes;
    const Status selected = SelectVelocity(c, choice, &stream, &notes);
    if (selected.ok() && !notes.empty()) {
      // The summary note without the path (said above) or the reason (ditto).
      std::string summary = notes.front().substr(notes.front().find(": ") + 2);
      const auto reason = summary.rfind(" [");
      if (reason != std::string::npos) summary.resize(reason);
      out += "  " + summary + "\n";
      const double rate = MedianSampleRateHz(stream.t_s);
      out += "  median rate " + Fixed(rate, 2) + " Hz\n";
    } else if (!selected.ok()) {
      out += "  cannot be read: " + selected.message() + "\n";
    }
  } else {
    out += "velocity source: none by default: " + status.message() + "\n";
  }
  const ImuReport imu = MakeImuReport(c, o);
  if (imu.shown) {
    const ImuChoice& ch = imu.choice;
    if (ch.imu != nullptr) {
      out += "imu source: " + ImuSelectionFlags(*ch.imu) + " (" + ch.imu->type + ", " +
             Fixed(imu.imu_rate_hz, 1) + " Hz, body frame " + ch.imu->frame + ")" +
             (ch.imu_why.empty() ? "" : "; " + ch.imu_why) + "\n";
    } else {
      out += "imu source: none\n";
    }
    if (ch.attitude_own) {
      out += "attitude source: the velocity's own orientation (" + Fixed(imu.attitude_rate_hz, 1) +
             " Hz)\n";
    } else if (ch.attitude_series != nullptr) {
      out += "attitude source: " + AttitudeSelectionFlags(*ch.attitude_series) + " (" +
             ch.attitude_series->type + ", " + Fixed(imu.attitude_rate_hz, 1) + " Hz)" +
             (ch.attitude_why.empty() ? "" : "; " + ch.attitude_why) + "\n";
    } else {
      out += "attitude source: none\n";
    }
    out += "imu channel: " + (imu.on ? std::string("on") : "off: " + imu.why_off) + "\n";
  }
  for (const std::string& note : c.notes) out += "note: " + note + "\n";
  if (with_texts && !c.texts.empty()) {
    out += "messages in the log: " + std::to_string(c.texts.size()) + "\n";
    for (const LogText& t : c.texts) {
      out += "  " + Fixed(t.t_s, 3) + " s  " + t.text + "\n";
    }
  }
  return out;
}

namespace {

const char* KindName(SeriesKind k) {
  switch (k) {
    case SeriesKind::kVelocityBody: return "velocity_body";
    case SeriesKind::kVelocityWorld: return "velocity_world";
    case SeriesKind::kPose: return "pose";
    case SeriesKind::kAttitude: return "attitude";
    case SeriesKind::kImu: return "imu";
    case SeriesKind::kOther: return "other";
  }
  return "other";
}

}  // namespace

std::string FormatInspectJson(const LogContents& c, const ReadOptions& o,
                              bool with_texts) {
  // One line, a blank after each comma and colon, every control character
  // as \u00XX.
  JsonWriter json(JsonWriter::Layout::kSpaced, JsonWriter::ControlEscapes::kUnicode);
  json.BeginObject();
  json.Key("file").String(c.path);
  json.Key("format").String(FormatName(c.format));
  json.Key("series").BeginArray();
  for (const Series& s : c.series) {
    const double span = s.last_t_s - s.first_t_s;
    const double rate = s.count > 1 && span > 0 ? (s.count - 1) / span : NAN;
    json.BeginObject();
    json.Key("topic").String(s.topic);
    json.Key("type").String(s.type);
    json.Key("instance");
    if (s.instance >= 0) {
      json.Int(s.instance);
    } else {
      json.Null();
    }
    json.Key("count").Int(static_cast<long long>(s.count));
    json.Key("rate_hz").Number(rate);
    json.Key("first_t_s").Number(s.first_t_s);
    json.Key("last_t_s").Number(s.last_t_s);
    json.Key("use").String(KindName(s.kind));
    // The flags that select the series for what it is used for.
    json.Key("flags").String(s.kind == SeriesKind::kImu        ? ImuSelectionFlags(s)
                             : s.kind == SeriesKind::kAttitude ? AttitudeSelectionFlags(s)
                                                               : SelectionFlags(s));
    json.EndObject();
  }
  json.EndArray();
  // The default choice, or why there is none.
  const Series* chosen = nullptr;
  std::string why;
  const Status status = internal::ChooseSeries(c, o, &chosen, &why);
  json.Key("default").BeginObject().Key("flags");
  if (status.ok()) {
    json.String(SelectionFlags(*chosen)).Key("reason").String(why);
  } else {
    json.Null().Key("reason").String(status.message());
  }
  json.EndObject();
  const ImuReport imu = MakeImuReport(c, o);
  if (imu.shown) {
    const ImuChoice& ch = imu.choice;
    json.Key("imu").BeginObject();
    json.Key("candidates").BeginArray();
    for (const Series* s : ch.imu_candidates) json.String(ImuSelectionFlags(*s));
    json.EndArray();
    json.Key("flags");
    if (ch.imu != nullptr) {
      json.String(ImuSelectionFlags(*ch.imu));
    } else {
      json.Null();
    }
    json.Key("reason").String(ch.imu_why);
    json.Key("rate_hz").Number(imu.imu_rate_hz);
    json.Key("attitude");
    if (ch.attitude_own) {
      json.String("own");
    } else if (ch.attitude_series != nullptr) {
      json.String(AttitudeSelectionFlags(*ch.attitude_series));
    } else {
      json.Null();
    }
    json.Key("attitude_reason").String(ch.attitude_why);
    json.Key("attitude_rate_hz").Number(imu.attitude_rate_hz);
    json.Key("channel").String(imu.on ? "on" : "off");
    json.Key("off_reason").String(imu.why_off);
    json.EndObject();
  }
  json.Key("notes").BeginArray();
  for (const std::string& note : c.notes) json.String(note);
  json.EndArray();
  if (with_texts) {
    json.Key("texts").BeginArray();
    for (const LogText& text : c.texts) {
      json.BeginObject().Key("t_s").Number(text.t_s).Key("text").String(text.text).EndObject();
    }
    json.EndArray();
  }
  json.EndObject();
  return json.str();
}

}  // namespace lostplot::readers
