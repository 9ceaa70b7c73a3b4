// Command-line parsing for the trajdiff subcommands.
#include "app/args.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace td::app {
using engine::UsageError;

Args::Args(int argc, char** argv, int first, std::vector<std::string> boolFlags) {
  boolFlags.push_back("help");
  boolFlags.push_back("h");
  for (int i = first; i < argc; ++i) {
    std::string tok = argv[i];
    if (tok.rfind("--", 0) == 0 || (tok.size() == 2 && tok[0] == '-' && tok[1] == 'h')) {
      std::string name = tok.substr(tok[1] == '-' ? 2 : 1);
      auto eq = name.find('=');
      if (eq != std::string::npos) {
        m_values[name.substr(0, eq)].push_back(name.substr(eq + 1));
      } else if (std::find(boolFlags.begin(), boolFlags.end(), name) != boolFlags.end()) {
        m_values[name].push_back("1");
      } else {
        if (i + 1 >= argc) throw UsageError("--" + name + " needs a value");
        m_values[name].push_back(argv[++i]);
      }
    } else {
      m_positional.push_back(tok);
    }
  }
}

std::string Args::get(const std::string& name, const std::string& def) const {
  auto it = m_values.find(name);
  return it == m_values.end() ? def : it->second.back();
}

std::string Args::require(const std::string& name) const {
  auto it = m_values.find(name);
  if (it == m_values.end()) throw UsageError("missing required --" + name);
  return it->second.back();
}

std::vector<std::string> Args::getAll(const std::string& name) const {
  auto it = m_values.find(name);
  return it == m_values.end() ? std::vector<std::string>{} : it->second;
}

std::string Args::getChoice(const std::string& name, const std::vector<std::string>& choices,
                            const std::string& def) const {
  const std::string v = get(name, def);
  for (const auto& c : choices)
    if (v == c) return v;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  throw UsageError("--" + name + " must be one of " + list + ", got '" + v + "'");
}

int Args::getInt(const std::string& name, int def) const {
  return getInt(name, def, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
}

int Args::getInt(const std::string& name, int def, long long lo, long long hi) const {
  if (!has(name)) return def;
  const std::string v = get(name);
  char* end = nullptr;
  errno = 0;
  const long long r = std::strtoll(v.c_str(), &end, 10);
  if (end == v.c_str() || *end) throw UsageError("--" + name + " expects an integer, got '" + v + "'");
  const bool full = lo == std::numeric_limits<int>::min() && hi == std::numeric_limits<int>::max();
  if (errno == ERANGE || r < lo || r > hi)
    throw UsageError("--" + name + " must be " +
                     (full ? std::string("an integer that fits in 32 bits")
                           : "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]") +
                     ", got '" + v + "'");
  return static_cast<int>(r);
}

double Args::getDouble(const std::string& name, double def) const {
  if (!has(name)) return def;
  const std::string v = get(name);
  char* end = nullptr;
  const double r = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end) throw UsageError("--" + name + " expects a number, got '" + v + "'");
  if (!std::isfinite(r)) throw UsageError("--" + name + " expects a finite number, got '" + v + "'");
  return r;
}

void Args::allowOnly(const std::vector<std::string>& known) const {
  for (const auto& kv : m_values) {
    if (kv.first == "help" || kv.first == "h") continue;
    if (std::find(known.begin(), known.end(), kv.first) == known.end())
      throw UsageError("unknown option --" + kv.first);
  }
}

}  // namespace td::app
