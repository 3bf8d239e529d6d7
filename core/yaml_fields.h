// Reading and writing YAML parameter lists (scene descriptions, drift
// profiles, suites, the net's configuration, Lidar tables). Header-only; the
// including target links yaml-cpp.
//
// A parameter list is a template `Visit(V& v, Params& p)` that calls
// v.Field(key, value[, lo, hi]) / v.Section(key, body) in a fixed order; the
// Reader applies a YAML node onto defaults (checking type, range and unknown
// keys), the Writer emits every key in that order (the resolved form), so the
// two cannot disagree. Every Reader error is a calica::InputError
// "FILE:LINE: key 'a.b': reason" (FILE the `source` given, LINE 1-based, left
// out when unknown); a caller whose contract is ConfigError converts it.
#pragma once

#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace calica::yaml_fields {

// Shortest decimal text that reads back to the same double ("1.0" for 1).
inline std::string FormatDouble(double x) {
  // Shortest representation that reads back to the same double.
  char buffer[40];
  if (x == std::floor(x) && std::abs(x) < 1e15) {
    std::snprintf(buffer, sizeof(buffer), "%.1f", x);
    return buffer;
  }
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, x);
    if (std::strtod(buffer, nullptr) == x) break;
  }
  std::string s = buffer;
  // Keep it a float for readers that care (1 -> 1.0).
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

// The 1-based line of a YAML mark or node, 0 when yaml-cpp does not know
// it; LineText: the same as InputError's location ("" when unknown).
inline int LineNumber(const YAML::Mark& mark) { return mark.line >= 0 ? mark.line + 1 : 0; }
inline int LineNumber(const YAML::Node& node) { return LineNumber(node.Mark()); }
inline std::string LineText(const YAML::Mark& mark) {
  const int line = LineNumber(mark);
  return line > 0 ? std::to_string(line) : "";
}
inline std::string LineText(const YAML::Node& node) { return LineText(node.Mark()); }

// Throws InputError(source, LINE, ...) at the first map (at any depth) that
// holds a key twice: YAML forbids it, and yaml-cpp would keep both and look up
// the first. A document deeper than 64 levels or of more than 200 000 nodes
// counted through its aliases (a "billion laughs" file: a few hundred bytes,
// 10^9 nodes) is refused too; calica's files have a few hundred.
class DuplicateKeyCheck {
 public:
  explicit DuplicateKeyCheck(const std::string& source) : source_(source) {}
  void Walk(const YAML::Node& node) {
    if (++visited_ > kMaxNodes || path_.size() > kMaxDepth)
      throw InputError(source_, LineText(node), "YAML document too deep or too large (more than 64 levels or 200000 nodes through its aliases)");
    if (node.IsMap()) {
      std::set<std::string> keys;
      for (const auto& kv : node) {
        path_.push_back(kv.first.IsScalar() ? kv.first.Scalar() : "?");
        if (!keys.insert(path_.back()).second) throw InputError(source_, LineText(kv.first), "key '" + Path() + "': duplicate key");
        Walk(kv.second);
        path_.pop_back();
      }
    } else if (node.IsSequence()) {
      for (size_t i = 0; i < node.size(); ++i) {
        path_.push_back("[" + std::to_string(i) + "]");
        Walk(node[i]);
        path_.pop_back();
      }
    }
  }

 private:
  static constexpr size_t kMaxNodes = 200000, kMaxDepth = 64;
  std::string Path() const {
    std::string p;
    for (const std::string& k : path_) p += (p.empty() || k[0] == '[' ? "" : ".") + k;
    return p;
  }
  const std::string& source_;
  size_t visited_ = 0;
  std::vector<std::string> path_;
};

inline void CheckNoDuplicateKeys(const YAML::Node& node, const std::string& source) { DuplicateKeyCheck(source).Walk(node); }

// Parses YAML text: a syntax error is an InputError naming `source` and the
// line. Nothing else is checked.
inline YAML::Node ParseYamlText(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, LineText(e.mark), "YAML syntax: " + e.msg);
  }
}

// Parses YAML text of any kind (an empty text is a null node) and checks it
// for duplicate keys and its size (DuplicateKeyCheck).
inline YAML::Node LoadYamlDocument(const std::string& text, const std::string& source) {
  const YAML::Node root = ParseYamlText(text, source);
  CheckNoDuplicateKeys(root, source);
  return root;
}

// Parses YAML text that must be a map: a syntax error or another kind of
// document is an InputError naming `source` (and the line, when known);
// `expected` completes "expected a YAML map with ...".
inline YAML::Node LoadYamlMap(const std::string& text, const std::string& source, const std::string& expected) {
  const YAML::Node root = ParseYamlText(text, source);
  if (!root.IsMap()) throw InputError(source, "", "expected a YAML map with " + expected);
  CheckNoDuplicateKeys(root, source);
  return root;
}

// Applies a YAML map onto defaults, checking every key.

class Reader {
 public:
  // `prefix` names the node in messages ("components[2]").
  Reader(const YAML::Node& root, std::string source, std::string prefix = "") : source_(std::move(source)) {
    stack_.push_back({root, std::move(prefix), {}, {}});
  }

  // From now on a section key given without a value (`model:` or `model: ~`)
  // reads as an empty section (all defaults) instead of an error.
  void AllowNullSections() { null_sections_ = true; }

  template <typename T>
  void Field(const char* key, T& value, T lo, T hi) {
    const YAML::Node node = Lookup(key);
    if (!node) {
      // A range may depend on keys read before it (a lot narrower than the
      // default houses): the value kept, the default, must lie in it too.
      if (value < lo || value > hi) {
        std::ostringstream s;
        s << "default " << value << " outside [" << lo << ", " << hi << "]: set it";
        Throw(stack_.back().node, key, s.str());
      }
      return;
    }
    if (!node.IsScalar()) Throw(node, key, "expected a number");
    T parsed{};
    if (!YAML::convert<T>::decode(node, parsed)) Throw(node, key, "expected a number, got '" + node.Scalar() + "'");
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(parsed)) Throw(node, key, "value must be finite");
    }
    if (parsed < lo || parsed > hi) {
      std::ostringstream s;
      s << "value " << node.Scalar() << " outside [" << lo << ", " << hi << "]";
      Throw(node, key, s.str());
    }
    value = parsed;
  }
  // A number without a range of its own (the caller's Check() bounds it):
  // any finite value of the type.
  template <typename T, typename = std::enable_if_t<std::is_arithmetic_v<T> && !std::is_same_v<T, bool>>>
  void Field(const char* key, T& value) {
    Field(key, value, std::numeric_limits<T>::lowest(), std::numeric_limits<T>::max());
  }
  void Field(const char* key, bool& value) {
    const YAML::Node node = Lookup(key);
    if (!node) return;
    if (!node.IsScalar() || !YAML::convert<bool>::decode(node, value))
      Throw(node, key, "expected true or false, got '" + (node.IsScalar() ? node.Scalar() : std::string("?")) + "'");
  }
  // Any non-empty string.
  void Field(const char* key, std::string& value) {
    const YAML::Node node = Lookup(key);
    if (!node) return;
    if (!node.IsScalar() || node.Scalar().empty()) Throw(node, key, "expected a non-empty string");
    value = node.Scalar();
  }
  void Field(const char* key, std::string& value, std::initializer_list<const char*> allowed) {
    const YAML::Node node = Lookup(key);
    if (!node) return;
    if (!node.IsScalar()) Throw(node, key, "expected a string");
    std::string options;
    for (const char* a : allowed) {
      if (node.Scalar() == a) {
        value = node.Scalar();
        return;
      }
      options += (options.empty() ? "" : ", ") + std::string(a);
    }
    Throw(node, key, "value '" + node.Scalar() + "' is not one of: " + options);
  }
  template <size_t N>
  void Field(const char* key, std::array<double, N>& value, double lo, double hi) {
    const YAML::Node node = Lookup(key);
    if (!node) return;
    if (!node.IsSequence() || node.size() != N) Throw(node, key, "expected a list of " + std::to_string(N) + " numbers");
    for (size_t i = 0; i < N; ++i) {
      double x = 0;
      if (!node[i].IsScalar() || !YAML::convert<double>::decode(node[i], x) || !std::isfinite(x))
        Throw(node[i], key, "expected a finite number at index " + std::to_string(i));
      if (x < lo || x > hi) Throw(node[i], key, "value " + node[i].Scalar() + " outside [" + FormatDouble(lo) + ", " + FormatDouble(hi) + "]");
      value[i] = x;
    }
  }

  void Section(const char* key, const std::function<void()>& body) {
    const YAML::Node node = Lookup(key);
    if (!node) return;
    if (null_sections_ && node.IsNull()) return;
    if (!node.IsMap()) Throw(node, key, "expected a map of keys");
    stack_.push_back({node, Prefix() + key, {}, {}});
    body();
    CheckNoUnknownKeys();
    stack_.pop_back();
  }

  // A key that must be given (defaults cannot stand in for it); call before
  // reading it.
  void Require(const char* key) {
    const YAML::Node& here = stack_.back().node;
    if (!here[key]) Throw(here, key, "missing");
  }

  // The node at `key` of the current section (undefined when absent), marked
  // as known, for values read by hand (lists of records); KeyPath(key) is the
  // name to give a Reader of it or an error about it.
  YAML::Node Raw(const char* key) { return Lookup(key); }
  std::string KeyPath(const std::string& key) const { return Prefix() + key; }
  const std::string& source() const { return source_; }

  // A cross-field error reported at `key` of the current section.
  void Fail(const char* key, const std::string& reason) {
    const YAML::Node& here = stack_.back().node;
    const YAML::Node node = here[key];
    Throw(node ? node : here, key, reason);
  }

  void CheckNoUnknownKeys() {
    const Level& level = stack_.back();
    for (const auto& kv : level.node) {
      const std::string k = kv.first.Scalar();
      if (!level.seen.count(k)) {
        std::string known;
        for (const std::string& s : level.order) known += (known.empty() ? "" : ", ") + s;
        Throw(kv.first, k.c_str(), "unknown key (known here: " + known + ")");
      }
    }
  }

  void MarkSeen(const char* key) {
    stack_.back().seen.insert(key);
    stack_.back().order.push_back(key);
  }

  [[noreturn]] void Throw(const YAML::Node& node, const std::string& key, const std::string& reason) const {
    throw InputError(source_, LineText(node), "key '" + Prefix() + key + "': " + reason);
  }

 private:
  struct Level {
    YAML::Node node;
    std::string name;
    std::set<std::string> seen;
    std::vector<std::string> order;
  };
  YAML::Node Lookup(const char* key) {
    MarkSeen(key);
    const YAML::Node node = stack_.back().node;  // const: lookups never insert
    return node[key];
  }
  std::string Prefix() const { return stack_.back().name.empty() ? "" : stack_.back().name + "."; }

  std::string source_;
  std::vector<Level> stack_;
  bool null_sections_ = false;
};

// Emits every key in visiting order.

class Writer {
 public:
  explicit Writer(YAML::Emitter& out) : out_(out) {}
  template <typename T>
  void Field(const char* key, T& value, T, T) {
    out_ << YAML::Key << key << YAML::Value;
    if constexpr (std::is_floating_point_v<T>) out_ << FormatDouble(value);
    else out_ << value;
  }
  template <typename T, typename = std::enable_if_t<std::is_arithmetic_v<T> && !std::is_same_v<T, bool>>>
  void Field(const char* key, T& value) {
    Field(key, value, T{}, T{});
  }
  void Field(const char* key, bool& value) { out_ << YAML::Key << key << YAML::Value << (value ? "true" : "false"); }
  void Field(const char* key, std::string& value) { out_ << YAML::Key << key << YAML::Value << value; }
  void Field(const char* key, std::string& value, std::initializer_list<const char*>) {
    out_ << YAML::Key << key << YAML::Value << value;
  }
  template <size_t N>
  void Field(const char* key, std::array<double, N>& value, double, double) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (double x : value) out_ << FormatDouble(x);
    out_ << YAML::EndSeq;
  }
  void Section(const char* key, const std::function<void()>& body) {
    out_ << YAML::Key << key << YAML::Value << YAML::BeginMap;
    body();
    out_ << YAML::EndMap;
  }
  void Fail(const char*, const std::string&) {}

 private:
  YAML::Emitter& out_;
};

}  // namespace calica::yaml_fields
