#include "duav/config_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <sstream>

namespace duav {

namespace {

int line_of_mark(const YAML::Node& node) {
  return node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
}

/// Walks the tree once: every mapping's keys must be distinct. Keys are compared as their
/// scalar text; a non-scalar key is left to the section that reads the mapping (it is never a
/// known key). `path` is the dotted key of `node`, as the readers report it.
void check_tree(const YAML::Node& node, const std::string& source, const std::string& path,
                std::size_t& visited) {
  if (++visited > kMaxYamlNodes) {
    throw ConfigError(source, path, line_of_mark(node),
                      "the document holds more than " + std::to_string(kMaxYamlNodes) +
                          " nodes (aliases counted where they are used)");
  }
  if (node.IsMap()) {
    std::map<std::string, int> first_line;
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) continue;
      const std::string& key = kv.first.Scalar();
      const std::string dotted = path.empty() ? key : path + "." + key;
      const int line = line_of_mark(kv.first);
      const auto [it, inserted] = first_line.emplace(key, line);
      if (!inserted) {
        throw ConfigError(source, dotted, line,
                          "duplicate key: given on line " + std::to_string(it->second) +
                              " and again on line " + std::to_string(line) +
                              " (YAML keeps only one; remove or merge them)");
      }
      check_tree(kv.second, source, dotted, visited);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      check_tree(node[i], source, path + "[" + std::to_string(i) + "]", visited);
    }
  }
}

}  // namespace

YAML::Node load_yaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(source, "", e.mark.line + 1, "YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source, "", e.mark.line >= 0 ? e.mark.line + 1 : 0, "YAML error: " + e.msg);
  }
  std::size_t visited = 0;
  check_tree(root, source, "", visited);
  return root;
}

struct ConfigSection::Impl {
  YAML::Node node;
};

ConfigSection::ConfigSection(const YAML::Node& node, std::shared_ptr<const ConfigOrigin> origin,
                             std::string path)
    : node_(std::make_unique<Impl>(Impl{node})),
      origin_(std::move(origin)),
      path_(std::move(path)) {
  if (node.IsDefined() && !node.IsNull() && !node.IsMap()) {
    const int line = node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
    throw ConfigError(origin_->file, path_, line, "expected a mapping of keys to values");
  }
}

// A copy views the same node (a YAML::Node is a handle) with its own record of the keys read.
ConfigSection::ConfigSection(const ConfigSection& other)
    : node_(std::make_unique<Impl>(*other.node_)),
      origin_(other.origin_),
      path_(other.path_),
      read_(other.read_) {}
ConfigSection::ConfigSection(ConfigSection&& other) noexcept = default;
ConfigSection& ConfigSection::operator=(const ConfigSection& other) {
  if (this != &other) *this = ConfigSection(other);
  return *this;
}
ConfigSection& ConfigSection::operator=(ConfigSection&& other) noexcept = default;
ConfigSection::~ConfigSection() = default;

std::string ConfigSection::dotted(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

int ConfigSection::line_of(const std::string& key) const {
  if (origin_->overridden_keys.count(dotted(key))) return 0;
  const YAML::Node& node = node_->node;
  if (node.IsMap()) {
    for (const auto& kv : node) {
      if (kv.first.Scalar() == key) return kv.first.Mark().line + 1;
    }
  }
  return node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
}

void ConfigSection::fail(const std::string& key, const std::string& message) const {
  const std::string full = dotted(key);
  std::string file = origin_->file;
  if (origin_->overridden_keys.count(full)) file += " (--set " + full + ")";
  throw ConfigError(file, full, line_of(key), message);
}

bool ConfigSection::has(const std::string& key) const {
  // Through a const node: a lookup on a mutable one would insert the key it looks for.
  const YAML::Node& node = node_->node;
  return node.IsMap() && node[key].IsDefined() && !node[key].IsNull();
}

YAML::Node ConfigSection::child(const std::string& key) {
  read_.insert(key);
  return node_->node.IsMap() ? node_->node[key] : YAML::Node(YAML::NodeType::Undefined);
}

YAML::Node ConfigSection::raw(const std::string& key) {
  return child(key);
}

namespace {
std::string range_text(const NumberRange& r) {
  std::ostringstream os;
  os << (r.min_exclusive ? "(" : "[") << r.min << ", " << r.max << (r.max_exclusive ? ")" : "]");
  return os.str();
}

bool in_range(double v, const NumberRange& r) {
  if (r.min_exclusive ? !(v > r.min) : !(v >= r.min)) return false;
  if (r.max_exclusive ? !(v < r.max) : !(v <= r.max)) return false;
  return true;
}
}  // namespace

double ConfigSection::number(const std::string& key, double fallback, NumberRange range) {
  const YAML::Node n = child(key);
  double value = fallback;
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsScalar()) fail(key, "expected a number");
    try {
      value = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(value)) fail(key, "must be finite, got '" + n.Scalar() + "'");
  }
  if (!in_range(value, range)) {
    std::ostringstream os;
    os << "value " << value << " is out of range " << range_text(range);
    fail(key, os.str());
  }
  return value;
}

std::int64_t ConfigSection::integer(const std::string& key, std::int64_t fallback, std::int64_t min,
                                    std::int64_t max) {
  const YAML::Node n = child(key);
  std::int64_t value = fallback;
  if (n.IsDefined() && !n.IsNull()) {
    if (!n.IsScalar()) fail(key, "expected an integer");
    try {
      value = n.as<std::int64_t>();
    } catch (const YAML::Exception&) {
      fail(key, "expected an integer, got '" + n.Scalar() + "'");
    }
  }
  if (value < min || value > max) {
    fail(key, "value " + std::to_string(value) + " is out of range [" + std::to_string(min) + ", " +
                  std::to_string(max) + "]");
  }
  return value;
}

bool ConfigSection::boolean(const std::string& key, bool fallback) {
  const YAML::Node n = child(key);
  if (!n.IsDefined() || n.IsNull()) return fallback;
  if (!n.IsScalar()) fail(key, "expected true or false");
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "expected true or false, got '" + n.Scalar() + "'");
  }
}

std::string ConfigSection::string(const std::string& key, const std::string& fallback) {
  const YAML::Node n = child(key);
  if (!n.IsDefined() || n.IsNull()) return fallback;
  if (!n.IsScalar()) fail(key, "expected a string");
  return n.Scalar();
}

std::string ConfigSection::folder_name(const std::string& key, const std::string& fallback) {
  const std::string name = string(key, fallback);
  if (name.empty()) fail(key, "must not be empty (it names the output folder)");
  if (name == "." || name == "..") {
    fail(key, "must not be '" + name + "': it names a folder inside the output root");
  }
  if (name.size() > 200) fail(key, "must be at most 200 characters (it names a folder)");
  for (const char c : name) {
    if (c == '/' || c == '\\') {
      fail(key, "'" + name + "' must be one folder name, without '/' or '\\'");
    }
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      fail(key, "must not hold control characters (it names a folder)");
    }
  }
  return name;
}

std::vector<double> ConfigSection::numbers(const std::string& key,
                                           const std::vector<double>& fallback) {
  const YAML::Node n = child(key);
  if (!n.IsDefined() || n.IsNull()) return fallback;
  if (!n.IsSequence()) fail(key, "expected a list of numbers");
  std::vector<double> out;
  for (const auto& item : n) {
    double v = 0.0;
    try {
      v = item.as<double>();
    } catch (const YAML::Exception&) {
      fail(key,
           "expected a list of numbers, got '" + (item.IsScalar() ? item.Scalar() : "?") + "'");
    }
    if (!std::isfinite(v)) fail(key, "list entries must be finite");
    out.push_back(v);
  }
  return out;
}

ConfigSection ConfigSection::section(const std::string& key) {
  const YAML::Node n = child(key);
  if (n.IsDefined() && !n.IsNull() && !n.IsMap()) fail(key, "expected a mapping of keys to values");
  return ConfigSection(n.IsDefined() ? n : YAML::Node(YAML::NodeType::Null), origin_, dotted(key));
}

std::vector<ConfigSection> ConfigSection::sections(const std::string& key) {
  const YAML::Node n = child(key);
  std::vector<ConfigSection> out;
  if (!n.IsDefined() || n.IsNull()) return out;
  if (!n.IsSequence()) fail(key, "expected a list of mappings");
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) fail(key, "entry " + std::to_string(i) + " must be a mapping");
    out.emplace_back(n[i], origin_, dotted(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

void ConfigSection::finish() const {
  const YAML::Node& node = node_->node;
  if (!node.IsMap()) return;
  for (const auto& kv : node) {
    const std::string key = kv.first.Scalar();
    if (!read_.count(key)) {
      const std::string full = dotted(key);
      std::string file = origin_->file;
      if (origin_->overridden_keys.count(full)) file += " (--set " + full + ")";
      throw ConfigError(file, full,
                        origin_->overridden_keys.count(full) ? 0 : kv.first.Mark().line + 1,
                        "unknown key");
    }
  }
}

std::string ConfigSection::describe_choices(const std::vector<std::string>& names) const {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

}  // namespace duav
