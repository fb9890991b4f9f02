// A synthetic context world as sessions (the service's and the CLI's input): each session is one
// day of one user, local time America/Los_Angeles; 'home' 06:00–08:00, 'lab' 09:00–12:00, 'gym'
// 18:00–19:00, a Wi-Fi scan every 20 s (each place its own access points, plus a random passer-by
// AP), four audio features every 10 s. Labels are one interval per visit. Deterministic per seed.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "ambulo/v1/context.pb.h"
#include "motion/core/session.h"
#include "storage/format/proto_convert.h"
#include "storage/format/session_dir.h"

namespace ambulo::testing {

struct WorldOptions {
  int users = 2;
  int days = 2;
  bool with_audio = true;
  bool with_wifi = true;
  std::uint64_t seed = 11;
  double noise = 1.0;  // scales the Wi-Fi and audio noise (1: 4 dB, half a loudness step)
};

inline std::vector<motion::Session> MakeWorldSessions(const WorldOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  struct Place {
    std::string name;
    double from_h, to_h;
    std::vector<std::pair<std::string, double>> aps;
    double loudness;
  };
  std::vector<motion::Session> out;
  for (int u = 0; u < o.users; ++u) {
    const std::string ap = "aa:00:00:00:0" + std::to_string(u) + ":0";
    const std::vector<Place> places = {{"home", 6, 8, {{ap + "1", -45}, {ap + "2", -70}}, 1.0},
                                       {"lab", 9, 12, {{ap + "3", -50}, {ap + "2", -85}}, 3.0},
                                       {"gym", 18, 19, {{ap + "4", -55}}, 5.0}};
    for (int d = 0; d < o.days; ++d) {
      motion::Session s;
      char id[64];
      std::snprintf(id, sizeof(id), "00000000-0000-4000-8000-%012d", u * 100 + d);
      s.meta.session_id = id;
      s.meta.patient_id = "U" + std::to_string(u);
      s.meta.device_id = "D" + std::to_string(u);
      // 08:00Z = 00:00 in Los Angeles (PST) on consecutive days.
      s.meta.start_time = "2026-12-0" + std::to_string(1 + d) + "T08:00:00Z";
      s.meta.start_time_unix_us = *storage::format::ParseRfc3339(s.meta.start_time);
      s.meta.timezone = "America/Los_Angeles";
      motion::AudioFeatures audio;
      audio.names = {"peak_freq_hz", "peak_energy", "avg_power", "total_energy"};
      for (const Place& p : places) {
        const double a = p.from_h * 3600, b = p.to_h * 3600;
        s.labels.push_back({a, b, "unknown", p.name});
        for (double t = a; t < b; t += 20) {
          for (const auto& [bssid, rssi] : p.aps) {
            s.wifi.push_back({t, bssid, static_cast<float>(std::clamp(rssi + 4.0 * o.noise * unit(rng), -100.0, -20.0))});
          }
          if (unit(rng) > 1.5) {  // access-point churn: a phone hotspot passing by
            s.wifi.push_back({t, "ee:ee:ee:ee:ee:0" + std::to_string(rng() % 10), -80.0f});
          }
        }
        for (double t = a; t < b; t += 10) {
          audio.t.push_back(t);
          audio.values.push_back(static_cast<float>(100 * p.loudness + 25 * o.noise * unit(rng)));
          audio.values.push_back(static_cast<float>(p.loudness + 0.5 * o.noise * unit(rng)));
          audio.values.push_back(static_cast<float>(p.loudness + 0.5 * o.noise * unit(rng)));
          audio.values.push_back(static_cast<float>(10 * p.loudness + 2.5 * o.noise * unit(rng)));
        }
      }
      if (!o.with_wifi) s.wifi.clear();
      if (o.with_audio) s.audio = std::move(audio);
      out.push_back(std::move(s));
    }
  }
  return out;
}

inline ambulo::v1::ContextObservations Observations(const motion::Session& s) {
  ambulo::v1::ContextObservations obs;
  *obs.mutable_metadata() = storage::format::ToProto(s.meta);
  *obs.mutable_wifi() = storage::format::ToProto(s.wifi);
  if (s.audio) *obs.mutable_audio() = storage::format::ToProto(*s.audio);
  return obs;
}

inline ambulo::v1::TrainContextRequest TrainRequest(const std::vector<motion::Session>& sessions,
                                                    const std::string& options_json, std::uint64_t seed) {
  ambulo::v1::TrainContextRequest req;
  for (const motion::Session& s : sessions) {
    ambulo::v1::ContextTrainingSession* ts = req.add_sessions();
    *ts->mutable_observations() = Observations(s);
    for (const motion::Label& l : s.labels) *ts->add_labels() = storage::format::ToProto(l);
  }
  req.set_options_json(options_json);
  req.set_seed(seed);
  return req;
}

}  // namespace ambulo::testing
