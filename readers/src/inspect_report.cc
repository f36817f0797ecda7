// The inspect report of a log (`lostplot inspect`): its topics with their
// counts, rates and spans, what lostplot can use each for, the default
// velocity source, as text or as one JSON object.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "internal.h"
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
    case SeriesKind::kOther: return "-";
  }
  return "-";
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
    json.Key("flags").String(SelectionFlags(s));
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
