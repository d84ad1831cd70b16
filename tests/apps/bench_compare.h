#pragma once
/// \file
/// Comparing two bench results.jsonl files field by field: what a sweep run
/// elsewhere (shards, Slurm) must share with the same sweep run locally.

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/apps/cli_harness.h"

namespace wallflow::testing {

inline std::vector<nlohmann::ordered_json> ReadResultsJsonl(const std::filesystem::path& p) {
  std::vector<nlohmann::ordered_json> out;
  std::istringstream in(Slurp(p));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(nlohmann::ordered_json::parse(line));
  }
  return out;
}

/// The summary fields measured on the wall clock: the only ones allowed to differ.
inline const std::set<std::string>& WallClockFields() {
  static const std::set<std::string> fields{"wall_time_s", "steps_per_s", "rays_per_s",
                                            "stage_times"};
  return fields;
}

/// Every row and every field of `actual` equals `expected`'s (numbers exactly),
/// but for the summaries' wall-clock fields; the same set of fields on both sides.
inline void ExpectSameResults(const std::vector<nlohmann::ordered_json>& actual,
                              const std::vector<nlohmann::ordered_json>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t i = 0; i < actual.size(); ++i) {
    const auto& a = actual[i];
    const auto& e = expected[i];
    ASSERT_EQ(a.size(), e.size()) << "row " << i << ": " << a.dump() << "\nvs " << e.dump();
    for (const auto& [key, value] : e.items()) {
      ASSERT_TRUE(a.contains(key)) << "row " << i << " lacks " << key;
      if (key != "summary") {
        EXPECT_EQ(a.at(key), value) << "row " << i << ", " << key;
        continue;
      }
      const auto& as = a.at("summary");
      EXPECT_EQ(as.size(), value.size()) << "row " << i;
      std::size_t compared = 0;
      for (const auto& [field, v] : value.items()) {
        if (WallClockFields().count(field) > 0) continue;
        ASSERT_TRUE(as.contains(field)) << "row " << i << " lacks summary." << field;
        EXPECT_EQ(as.at(field), v) << "row " << i << ", summary." << field;
        ++compared;
      }
      EXPECT_GT(compared, 20u) << "row " << i << ": too few deterministic fields compared";
    }
  }
}

}  // namespace wallflow::testing
