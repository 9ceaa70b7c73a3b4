// Validating JSON access: every failure names the file and the field path (frames[3].ego.vx).
#pragma once
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/core/error.hpp"

namespace td::engine::data {

class JsonField {
 public:
  JsonField(const nlohmann::json& j, std::string file, std::string path = "")
      : m_j(j), m_file(std::move(file)), m_path(std::move(path)) {}

  [[noreturn]] void fail(const std::string& problem) const {
    throw InputError(m_file, "field '" + (m_path.empty() ? std::string("<root>") : m_path) + "': " + problem);
  }
  const nlohmann::json& raw() const { return m_j; }
  bool has(const std::string& key) const { return m_j.is_object() && m_j.contains(key); }
  JsonField operator[](const std::string& key) const {
    if (!m_j.is_object()) fail("expected an object");
    const auto it = m_j.find(key);
    const std::string p = m_path.empty() ? key : m_path + "." + key;
    if (it == m_j.end()) throw InputError(m_file, "field '" + p + "': missing");
    return JsonField(*it, m_file, p);
  }
  JsonField at(size_t i) const { return JsonField(m_j.at(i), m_file, m_path + "[" + std::to_string(i) + "]"); }
  size_t size() const {
    if (!m_j.is_array()) fail("expected an array");
    return m_j.size();
  }
  double num() const {
    if (!m_j.is_number()) fail("expected a number");
    const double v = m_j.get<double>();
    if (!std::isfinite(v)) fail("not finite");
    return v;
  }
  int64_t integer() const {
    if (!m_j.is_number_integer()) fail("expected an integer");
    return m_j.get<int64_t>();
  }
  bool boolean() const {
    if (!m_j.is_boolean()) fail("expected true/false");
    return m_j.get<bool>();
  }
  std::string str() const {
    if (!m_j.is_string()) fail("expected a string");
    return m_j.get<std::string>();
  }
  std::vector<double> nums(size_t expected) const {
    const size_t n = size();
    if (n != expected) fail("expected " + std::to_string(expected) + " numbers, got " + std::to_string(n));
    std::vector<double> out(n);
    for (size_t i = 0; i < n; ++i) out[i] = at(i).num();
    return out;
  }
  std::vector<Eigen::Vector2d> points() const {
    std::vector<Eigen::Vector2d> out(size());
    for (size_t i = 0; i < out.size(); ++i) {
      const auto v = at(i).nums(2);
      out[i] = {v[0], v[1]};
    }
    return out;
  }
  const std::string& file() const { return m_file; }
  const std::string& path() const { return m_path; }

 private:
  const nlohmann::json& m_j;
  std::string m_file, m_path;
};

// Parses a JSON file; a syntax error becomes InputError(file, "invalid JSON: ...").
nlohmann::json parseJsonFile(const std::string& path);

}  // namespace td::engine::data

#include "engine/data/scene.hpp"

namespace td::engine::data {
// Shared by the evaluation reader (dataset.cpp) and the training reader (features.cpp).
EgoState parseEgo(const JsonField& f);
CameraCalibration parseCamera(const JsonField& f);
Eigen::Matrix4d parseMatrix4(const JsonField& f);
// The frame fields both readers need: token, timestamp, ego, sensor file names (relative).
void parseFrameSensors(const JsonField& f, Frame& out);
}  // namespace td::engine::data
