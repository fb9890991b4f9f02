// A small synthetic context world with known ground truth for the committee tests: three places
// visited at distinct times of day, each with its own access points and sound level.
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "motion/context/types.h"

namespace ambulo::motion::context::testing {

struct WorldOptions {
  int days = 4;
  double wifi_noise_db = 4.0;
  double audio_noise = 0.5;
  bool with_time = true;
  bool with_wifi = true;
  bool with_audio = true;
  std::uint64_t seed = 7;
};

// Each day: 'home' 06:00–08:00, 'lab' 09:00–12:00, 'gym' 18:00–19:00, one window per minute,
// one sequence per day.
inline ContextData MakeWorld(const WorldOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  struct Place {
    std::string name;
    double from_h, to_h;
    std::vector<std::pair<std::string, double>> aps;
    double loudness;
  };
  const std::vector<Place> places = {
      {"home", 6, 8, {{"aa:00:00:00:00:01", -45}, {"aa:00:00:00:00:02", -70}}, 1.0},
      {"lab", 9, 12, {{"aa:00:00:00:00:03", -50}, {"aa:00:00:00:00:02", -85}}, 3.0},
      {"gym", 18, 19, {{"aa:00:00:00:00:04", -55}}, 5.0}};
  ContextData d;
  d.audio_names = {"peak_freq_hz", "peak_energy", "avg_power", "total_energy"};
  for (int day = 0; day < o.days; ++day) {
    for (const Place& p : places) {
      for (double m = p.from_h * 60; m < p.to_h * 60; m += 1) {
        ContextWindow w;
        w.start_s = day * kSecondsPerDay + m * 60;
        w.end_s = w.start_s + 60;
        if (o.with_time) w.time = TimeOfDay{m * 60 + 30, day % 7};
        if (o.with_wifi) {
          WifiScan s;
          for (const auto& [bssid, rssi] : p.aps) {
            s.push_back({bssid, static_cast<float>(rssi + o.wifi_noise_db * unit(rng))});
          }
          w.wifi = s;
        }
        if (o.with_audio) {
          w.audio = std::vector<float>{
              static_cast<float>(100 * p.loudness + 50 * o.audio_noise * unit(rng)),
              static_cast<float>(p.loudness + o.audio_noise * unit(rng)),
              static_cast<float>(p.loudness + o.audio_noise * unit(rng)),
              static_cast<float>(10 * p.loudness + 5 * o.audio_noise * unit(rng))};
        }
        d.windows.push_back(std::move(w));
        d.labels.push_back(p.name);
        d.sequence.push_back(day);
      }
    }
  }
  return d;
}

}  // namespace ambulo::motion::context::testing
