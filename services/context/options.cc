#include "services/context/options.h"

#include <cmath>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

namespace ambulo::services::context {

namespace mc = motion::context;
using json = nlohmann::json;
using motion::InvalidArgument;
using motion::Status;

namespace {

Status Bad(const std::string& key, const std::string& what) {
  return InvalidArgument("options_json." + key + ": " + what);
}

Status GetString(const json& v, const std::string& key, std::string& out) {
  if (!v.is_string()) return Bad(key, "must be a string");
  out = v.get<std::string>();
  return Status::Ok();
}

Status GetNumber(const json& v, const std::string& key, double lo, double hi, double& out) {
  if (!v.is_number()) return Bad(key, "must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < lo || d > hi) {
    std::ostringstream ss;
    ss << "must be in [" << lo << ", " << hi << "], got " << d;
    return Bad(key, ss.str());
  }
  out = d;
  return Status::Ok();
}

Status GetInt(const json& v, const std::string& key, int lo, int hi, int& out) {
  if (!v.is_number_integer()) return Bad(key, "must be an integer");
  const auto i = v.get<std::int64_t>();
  if (i < lo || i > hi) {
    return Bad(key, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                        "], got " + std::to_string(i));
  }
  out = static_cast<int>(i);
  return Status::Ok();
}

}  // namespace

motion::StatusOr<TrainOptions> ParseTrainOptions(const std::string& text, std::uint64_t seed) {
  TrainOptions o;
  if (seed != 0) o.params.seed = seed;
  if (text.empty()) return o;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgument("options_json: not a JSON object");
  mc::ContextParams& p = o.params;
  for (const auto& [key, v] : j.items()) {
    if (key == "members") {
      std::string list;
      if (v.is_array()) {
        for (const json& m : v) {
          if (!m.is_string()) return Bad(key, "must be a string or an array of strings");
          list += m.get<std::string>() + ",";
        }
      } else {
        AMBULO_RETURN_IF_ERROR(GetString(v, key, list));
      }
      std::array<bool, mc::kNumMembers> use{};
      std::stringstream ss(list);
      std::string name;
      while (std::getline(ss, name, ',')) {
        if (name.empty()) continue;
        if (name == "time") use[0] = true;
        else if (name == "wifi") use[1] = true;
        else if (name == "audio") use[2] = true;
        else return Bad(key, "unknown member '" + name + "' (time, wifi, audio)");
      }
      if (!use[0] && !use[1] && !use[2]) return Bad(key, "names none of time, wifi, audio");
      p.use = use;
    } else if (key == "rule") {
      std::string s;
      AMBULO_RETURN_IF_ERROR(GetString(v, key, s));
      auto r = mc::ParseCombineRule(s);
      if (!r) return Bad(key, "must be vote, posterior or stacking");
      p.committee.rule = *r;
    } else if (key == "smoothing") {
      std::string s;
      AMBULO_RETURN_IF_ERROR(GetString(v, key, s));
      auto r = mc::ParseSmoothing(s);
      if (!r) return Bad(key, "must be none, hysteresis or hmm");
      p.committee.smoothing = *r;
    } else if (key == "unknown_below") {
      AMBULO_RETURN_IF_ERROR(GetNumber(v, key, 0.0, 1.0, p.committee.unknown_below));
    } else if (key == "hmm_dwell_s") {
      AMBULO_RETURN_IF_ERROR(GetNumber(v, key, 1e-3, 1e9, p.committee.hmm_mean_dwell_s));
    } else if (key == "window_s") {
      AMBULO_RETURN_IF_ERROR(GetNumber(v, key, 1e-3, 86400.0, o.window_s));
    } else if (key == "time_k") {
      AMBULO_RETURN_IF_ERROR(GetInt(v, key, 1, 100000, p.time.k));
    } else if (key == "day_of_week") {
      if (!v.is_boolean()) return Bad(key, "must be true or false");
      p.time.use_day_of_week = v.get<bool>();
    } else if (key == "wifi_k") {
      AMBULO_RETURN_IF_ERROR(GetInt(v, key, 1, 100000, p.wifi.k));
    } else if (key == "wifi_distance") {
      std::string s;
      AMBULO_RETURN_IF_ERROR(GetString(v, key, s));
      static const std::map<std::string, mc::WifiDistance> kD = {
          {"euclidean", mc::WifiDistance::kEuclidean},
          {"manhattan", mc::WifiDistance::kManhattan},
          {"sorensen", mc::WifiDistance::kSorensen}};
      if (!kD.count(s)) return Bad(key, "must be euclidean, manhattan or sorensen");
      p.wifi.distance = kD.at(s);
    } else if (key == "wifi_representation") {
      std::string s;
      AMBULO_RETURN_IF_ERROR(GetString(v, key, s));
      static const std::map<std::string, mc::WifiRepresentation> kR = {
          {"raw", mc::WifiRepresentation::kRaw},
          {"exponential", mc::WifiRepresentation::kExponential},
          {"powed", mc::WifiRepresentation::kPowed}};
      if (!kR.count(s)) return Bad(key, "must be raw, exponential or powed");
      p.wifi.representation = kR.at(s);
    } else if (key == "wifi_floor_dbm") {
      double f = 0;
      AMBULO_RETURN_IF_ERROR(GetNumber(v, key, -200.0, 0.0, f));
      p.wifi.floor_dbm = static_cast<float>(f);
    } else if (key == "boost_rounds") {
      AMBULO_RETURN_IF_ERROR(GetInt(v, key, 1, 10000, p.audio.rounds));
    } else if (key == "boost_depth") {
      AMBULO_RETURN_IF_ERROR(GetInt(v, key, 1, 32, p.audio.tree.max_depth));
    } else {
      return Bad(key, "unknown option");
    }
  }
  return o;
}

}  // namespace ambulo::services::context
