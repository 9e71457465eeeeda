// Shared by the benchmarks: collect each benchmark's median time while
// printing as usual, and run with 5 repetitions unless told otherwise.
#pragma once

#include <benchmark/benchmark.h>

#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <vector>

namespace relief::bench {

/// Median ns per iteration by benchmark name (the single run without
/// repetitions).
class Collector : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> ns;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      std::string name = r.run_name.function_name;
      if (r.run_type == Run::RT_Iteration && !ns.count(name)) {
        ns[name] = r.GetAdjustedRealTime();
      } else if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median") {
        ns[name] = r.GetAdjustedRealTime();
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

/// Splits off --out=FILE, adds the repetition defaults, initializes Google
/// Benchmark; returns the command line for the results page.
inline std::string init(int argc, char** argv, std::string& out) {
  static std::vector<char*> args;
  static char reps[] = "--benchmark_repetitions=5";
  static char only_aggregates[] = "--benchmark_report_aggregates_only=true";
  std::string cmd = std::string("build/bin/") +
                    (std::strrchr(argv[0], '/') ? std::strrchr(argv[0], '/') + 1 : argv[0]);
  bool has_reps = false;
  for (int i = 0; i < argc; ++i) {
    if (std::strncmp(argv[i], "--out=", 6) == 0) {
      out = argv[i] + 6;
      continue;
    }
    args.push_back(argv[i]);
    if (i > 0) cmd += std::string(" ") + argv[i];
    has_reps |= std::strncmp(argv[i], "--benchmark_repetitions", 23) == 0;
  }
  if (!has_reps) {
    args.push_back(reps);
    args.push_back(only_aggregates);
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  return cmd;
}

inline std::string today() {
  char date[32];
  std::time_t t = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d", std::gmtime(&t));
  return date;
}

}  // namespace relief::bench
