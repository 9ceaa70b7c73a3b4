// A small command-line parser for subcommands: --flag value, --flag=value, repeated flags, --help.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "engine/core/error.hpp"

namespace td::app {

class Args {
 public:
  // Parses argv[first..]; tokens that start with "--" are flags, the rest positional.
  // `boolFlags` lists flags that take no value.
  Args(int argc, char** argv, int first, std::vector<std::string> boolFlags = {});

  bool has(const std::string& name) const { return m_values.count(name) > 0; }
  bool help() const { return has("help") || has("h"); }
  std::string get(const std::string& name, const std::string& def = "") const;
  std::string require(const std::string& name) const;
  std::vector<std::string> getAll(const std::string& name) const;
  // An integer flag (def when absent). Text that is not an integer, or outside [lo, hi] (the int range
  // by default), is a UsageError naming the flag and the range, never a silently wrapped value.
  int getInt(const std::string& name, int def) const;
  int getInt(const std::string& name, int def, long long lo, long long hi) const;
  // A finite number (def when absent); "nan", "inf" and trailing text are UsageErrors.
  double getDouble(const std::string& name, double def) const;
  // The value of `name` (def when absent), which must be one of `choices`; otherwise UsageError.
  std::string getChoice(const std::string& name, const std::vector<std::string>& choices,
                        const std::string& def) const;
  const std::vector<std::string>& positional() const { return m_positional; }
  // Throws UsageError naming any flag not in `known`.
  void allowOnly(const std::vector<std::string>& known) const;

 private:
  std::map<std::string, std::vector<std::string>> m_values;
  std::vector<std::string> m_positional;
};

}  // namespace td::app
