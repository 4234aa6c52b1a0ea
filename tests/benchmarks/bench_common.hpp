// sphdem benchmarks — helpers shared by the suite's programs (bench_dambreak, bench_settle,
// bench_coupled): key=value arguments, the process's peak resident memory, the per-stage profile
// of a measured window, and the one machine-readable "RESULT key=value ..." line that
// tests/benchmarks/run_suite.py parses. Each program measures one configuration per process, so
// that the peak memory (VmHWM) belongs to that configuration alone.
#pragma once
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/scenes.hpp"

namespace bench {

// Arguments "key=value"; get() falls back to the default and marks the key as known, so that a
// misspelt key is reported by check_unused().
class Args {
 public:
  Args(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) {
      const char* eq = std::strchr(argv[i], '=');
      if (!eq) {
        std::fprintf(stderr, "argument '%s' is not key=value\n", argv[i]);
        std::exit(1);
      }
      kv_[std::string(argv[i], static_cast<std::size_t>(eq - argv[i]))] = eq + 1;
    }
  }
  std::string str(const std::string& k, const std::string& def) {
    used_[k] = true;
    auto it = kv_.find(k);
    return it == kv_.end() ? def : it->second;
  }
  double real(const std::string& k, double def) {
    const std::string v = str(k, "");
    return v.empty() ? def : std::atof(v.c_str());
  }
  long long integer(const std::string& k, long long def) {
    const std::string v = str(k, "");
    return v.empty() ? def : std::atoll(v.c_str());
  }
  void check_unused() const {
    for (const auto& e : kv_)
      if (!used_.count(e.first)) {
        std::fprintf(stderr, "unknown argument '%s'\n", e.first.c_str());
        std::exit(1);
      }
  }

 private:
  std::map<std::string, std::string> kv_;
  std::map<std::string, bool> used_;
};

// Peak resident set size of this process (VmHWM), in KiB; -1 when /proc is not there.
inline long long peak_rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atoll(line.c_str() + 6);
  return -1;
}

inline std::string info_text(sphdem_solver* s, const char* key) {
  int64_t n = 0;
  SPHDEM_CHECK(s, sphdem_info_string(s, key, nullptr, 0, &n));
  std::string v(static_cast<std::size_t>(n), '\0');
  SPHDEM_CHECK(s, sphdem_info_string(s, key, v.data(), n, &n));
  v.resize(std::strlen(v.c_str()));
  return v;
}

// The solver's cumulative per-stage seconds ("profile" info string: name calls seconds percent).
inline std::map<std::string, double> profile_seconds(sphdem_solver* s) {
  std::map<std::string, double> m;
  std::istringstream in(info_text(s, "profile"));
  std::string name;
  long long calls = 0;
  double sec = 0, pct = 0;
  while (in >> name >> calls >> sec >> pct) m[name] = sec;
  return m;
}

// Share of the measured wall time by stage, from two profile snapshots around the window;
// "unprofiled" is the wall time no stage timer covers (the per-step state backup, the stability
// limit scan, sorting, periodic wrapping, the host loop). Sorted by share, as
// "name:percent,name:percent,...".
inline std::string stage_shares(const std::map<std::string, double>& before,
                                const std::map<std::string, double>& after, double wall) {
  // a name with a '/' is a part of the stage before it ("grains.pack/rebuild"): listed after the
  // stages, not added to their sum
  std::vector<std::pair<double, std::string>> v, parts;
  double sum = 0;
  for (const auto& e : after) {
    auto it = before.find(e.first);
    const double d = e.second - (it == before.end() ? 0.0 : it->second);
    if (d <= 0) continue;
    if (e.first.find('/') != std::string::npos) {
      parts.push_back({d, e.first});
      continue;
    }
    sum += d;
    v.push_back({d, e.first});
  }
  if (wall > sum) v.push_back({wall - sum, "unprofiled"});
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  v.insert(v.end(), parts.begin(), parts.end());
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  for (std::size_t i = 0; i < v.size(); ++i) o << (i ? "," : "") << v[i].second << ":" << 100.0 * v[i].first / wall;
  return o.str();
}

// "RESULT key=value key=value ..." (values without spaces).
class Result {
 public:
  Result& add(const std::string& k, const std::string& v) {
    o_ << " " << k << "=" << v;
    return *this;
  }
  Result& add(const std::string& k, double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", v);
    return add(k, std::string(b));
  }
  Result& add(const std::string& k, long long v) { return add(k, std::to_string(v)); }
  void print() const {
    std::printf("RESULT%s\n", o_.str().c_str());
    std::fflush(stdout);
  }

 private:
  std::ostringstream o_;
};

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The measured part of a benchmark: warm-up steps, then `steps` timed steps; the stage profile
// before and after, the simulated time span and the mean neighbour count over the timed steps.
struct Measured {
  double seconds = 0, t_sim0 = 0, t_sim1 = 0, mean_neighbours = 0;
  double builds0 = 0;  // neighbourBuilds before the measured steps
  std::map<std::string, double> p0, p1;
};
inline Measured measure_steps(sphdem_solver* s, int warmup, int steps) {
  Measured m;
  for (int i = 0; i < warmup; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  m.p0 = profile_seconds(s);
  m.builds0 = scenes::info(s, "neighbourBuilds");
  SPHDEM_CHECK(s, sphdem_time(s, &m.t_sim0));
  double nb_sum = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) {
    SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    nb_sum += scenes::info(s, "meanNeighbours");
  }
  m.seconds = seconds_since(t0);
  m.p1 = profile_seconds(s);
  SPHDEM_CHECK(s, sphdem_time(s, &m.t_sim1));
  m.mean_neighbours = nb_sum / steps;
  return m;
}

}  // namespace bench
