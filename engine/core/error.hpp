// Error types shared by the engine and the app: usage errors (exit 2) and runtime/input errors (exit 1).
#pragma once
#include <stdexcept>
#include <string>

namespace td::engine {

// A runtime failure (exit code 1): bad file, bad data, failed computation.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input in a named file: the message always names the file and the problem.
class InputError : public Error {
 public:
  InputError(const std::string& file, const std::string& problem)
      : Error(file + ": " + problem), m_file(file) {}
  const std::string& file() const { return m_file; }

 private:
  std::string m_file;
};

// Bad command-line usage (exit code 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace td::engine
