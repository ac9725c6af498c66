// A settings struct's fields, each listed once: its JSON key, the member it fills and the range it
// must lie in. The default is the member's initializer, so one table gives the schema (defaults),
// reading (over the defaults, unknown keys named), writing and checking:
//
//   const Fields<SamplerOptions>& fields() {
//     static const Fields<SamplerOptions> f = Fields<SamplerOptions>()
//         .add("steps", &SamplerOptions::steps, at_least(1))
//         .add("cfg_scale", &SamplerOptions::cfg_scale);
//     return f;
//   }
//   SamplerOptions o = fields().read(user_json, "model/config.json (inference)");
//
// Errors name the key with its prefix: "run.json: key 'inference.steps' must be >= 1, got 0".
#pragma once
#include <cmath>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "util/config.h"
#include "util/error.h"

namespace tddm {

// A range check: empty when the value is fine, else what it must be ("must be >= 1").
template <class T>
using Rule = std::function<std::string(const T&)>;

// Numbers: NaN and infinities fail every range.
template <class T>
bool finite(const T& v) {
  if constexpr (std::is_floating_point_v<T>) return std::isfinite(v);
  return true;
}
template <class T>
Rule<T> at_least(T lo) {
  return [lo](const T& v) { return finite(v) && v >= lo ? "" : cat("must be >= ", lo); };
}
template <class T>
Rule<T> within(T lo, T hi) {
  return [lo, hi](const T& v) { return finite(v) && v >= lo && v <= hi ? "" : cat("must lie in [", lo, ", ", hi, "]"); };
}
// [lo, hi): a probability that must stay below 1 (dropout, EMA decay).
template <class T>
Rule<T> from_below(T lo, T hi) {
  return [lo, hi](const T& v) { return finite(v) && v >= lo && v < hi ? "" : cat("must lie in [", lo, ", ", hi, ")"); };
}
inline Rule<double> finite_positive() {
  return [](const double& v) { return std::isfinite(v) && v > 0 ? "" : std::string("must be a positive number"); };
}
inline Rule<std::string> one_of(std::vector<std::string> names) {
  return [names](const std::string& v) {
    for (const auto& n : names)
      if (v == n) return std::string();
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "\"" : ", \"") + n + "\"";
    return "must be one of " + list;
  };
}

template <class S>
class Fields {
 public:
  // key: dotted ("encoder.dropout" is {"encoder": {"dropout": ...}}); member: a pointer to member.
  template <class T>
  Fields&& add(std::string key, T S::*member, Rule<T> rule = {}) && {
    return std::move(*this).template add_at<T>(std::move(key), [member](auto& s) -> auto& { return s.*member; }, std::move(rule));
  }
  // The same for a nested member: access(s) returns a reference to it, for const and non-const s
  // (a generic lambda: [](auto& s) -> auto& { return s.augment.probability; }).
  template <class T, class Access>
  Fields&& add_at(std::string key, Access access, Rule<T> rule = {}) && {
    Field f;
    f.key = key;
    f.write = [access](const S& s, json& j) { j = access(s); };
    f.read = [access, key](S& s, const json& j, const std::string& where) { access(s) = get<T>(j, key, where); };
    if (rule)
      f.check = [access, rule](const S& s) {
        const std::string why = rule(access(s));
        return why.empty() ? why : why + ", got " + json(access(s)).dump();
      };
    fields_.push_back(std::move(f));
    return std::move(*this);
  }

  // A field with its own conversion (a pair of members as one list, a key that may be null).
  Fields&& add_custom(std::string key, std::function<void(const S&, json&)> write,
                      std::function<void(S&, const json&, const std::string&)> read,
                      std::function<std::string(const S&)> check = {}) && {
    fields_.push_back({std::move(key), std::move(write), std::move(read), std::move(check)});
    return std::move(*this);
  }

  // The members' values as JSON, keyed as listed.
  json write(const S& s) const {
    json out = json::object();
    for (const Field& f : fields_) f.write(s, slot(out, f.key));
    return out;
  }
  json defaults() const { return write(S{}); }

  // From user JSON: unknown keys and wrong types are errors naming the key under `prefix`.
  S read(const json& user, const std::string& where, const std::string& prefix = "") const {
    S s;
    read_into(s, resolve_config(defaults(), user, where), where);
    check(s, where, prefix);
    return s;
  }
  // From JSON already checked against a schema that holds these keys (no range checks).
  void read_into(S& s, const json& resolved, const std::string& where) const {
    for (const Field& f : fields_) f.read(s, resolved, where);
  }

  // Every range; the first violation is an error naming `prefix` + key.
  void check(const S& s, const std::string& where, const std::string& prefix = "") const {
    for (const Field& f : fields_) {
      if (!f.check) continue;
      const std::string why = f.check(s);
      TDDM_CHECK(why.empty(), where, ": key '", prefix, f.key, "' ", why);
    }
  }

 private:
  struct Field {
    std::string key;
    std::function<void(const S&, json&)> write;
    std::function<void(S&, const json&, const std::string&)> read;
    std::function<std::string(const S&)> check;
  };

  // The (created) JSON node at a dotted key.
  static json& slot(json& root, const std::string& key) {
    json* node = &root;
    size_t begin = 0;
    for (size_t dot; (dot = key.find('.', begin)) != std::string::npos; begin = dot + 1) node = &(*node)[key.substr(begin, dot - begin)];
    return (*node)[key.substr(begin)];
  }

  std::vector<Field> fields_;
};

}  // namespace tddm
