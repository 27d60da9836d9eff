// The sections of canary-station's JSON config file (config.h:
// ApplyConfigJson reads the file and hands each section here), and the
// checks they share. Internal to server/app; not an interface.
#ifndef CANARY_SERVER_APP_CONFIG_SECTIONS_H_
#define CANARY_SERVER_APP_CONFIG_SECTIONS_H_

#include <functional>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

#include "common/result.h"
#include "server/app/config.h"

namespace canary::server::config_internal {

using Json = nlohmann::json;

// obj[key] as a finite number, or an error naming where.key.
Result<double> NumberField(const Json& obj, const char* key,
                           const std::string& where);
// An error for the first key of 'obj' not in 'allowed' (a typo must not
// leave a default in force silently).
Status CheckKeys(const Json& obj, std::initializer_list<const char*> allowed,
                 const std::string& where);

// An error unless 'obj' (the section 'where') is an object of 'allowed'
// keys only: "where must be an object", "unknown key 'where.k'".
Status CheckSection(const Json& obj, const std::string& where,
                    std::initializer_list<const char*> allowed);

// A number field with its range and where it goes.
struct RangedField {
  const char* key;
  double min, max;
  std::function<void(double)> set;
};
// Each field of 'fields' present in 'obj': checked against its range
// ("where.key must be min..max") and set.
Status ApplyRanged(const Json& obj, const std::string& where,
                   std::initializer_list<RangedField> fields);
inline std::function<void(double)> Into(double* field) {
  return [field](double v) { *field = v; };
}

// One section each: "site", "grid", "slam", "gas_map", "gas_sensors",
// "thresholds" (docs/configuration in the README).
Status ApplySiteJson(const Json& site, StationConfig* config);
Status ApplyGridJson(const Json& grid, StationConfig* config);
Status ApplySlamJson(const Json& slam, StationConfig* config);
Status ApplyGasMapJson(const Json& gm, StationConfig* config);
Status ApplyGasSensorsJson(const Json& gs, StationConfig* config);
Status ApplyThresholdsJson(const Json& th, StationConfig* config);

}  // namespace canary::server::config_internal

#endif  // CANARY_SERVER_APP_CONFIG_SECTIONS_H_
