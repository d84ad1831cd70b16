#pragma once
// Test names for parametrised tests over flow methods: "dis-fast" -> "dis_fast"
// (gtest names allow no '-').

#include <string>

namespace wallflow::vision::testing {

inline std::string MethodTestName(std::string method) {
  for (auto& c : method) c = (c == '-') ? '_' : c;
  return method;
}

}  // namespace wallflow::vision::testing
