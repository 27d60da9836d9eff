#include "server/app/config_sections.h"

#include <cmath>
#include <optional>
#include <sstream>

namespace canary::server::config_internal {

Result<double> NumberField(const Json& obj, const char* key,
                           const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end() || !it->is_number() ||
      !std::isfinite(it->get<double>())) {
    return MakeError("bad_config",
                     where + "." + key + " must be a finite number");
  }
  return it->get<double>();
}

Status CheckKeys(const Json& obj, std::initializer_list<const char*> allowed,
                 const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok)
      return MakeError("bad_config", "unknown key '" + where + it.key() + "'");
  }
  return OkStatus();
}

Status CheckSection(const Json& obj, const std::string& where,
                    std::initializer_list<const char*> allowed) {
  if (!obj.is_object())
    return MakeError("bad_config", where + " must be an object");
  return CheckKeys(obj, allowed, where + ".");
}

Status ApplyRanged(const Json& obj, const std::string& where,
                   std::initializer_list<RangedField> fields) {
  for (const RangedField& f : fields) {
    if (!obj.contains(f.key)) continue;
    auto v = NumberField(obj, f.key, where);
    if (!v) return Unexpected{v.error()};
    if (*v < f.min || *v > f.max) {
      std::ostringstream m;
      m << where << "." << f.key << " must be " << f.min << ".." << f.max;
      return MakeError("bad_config", m.str());
    }
    f.set(*v);
  }
  return OkStatus();
}

Status ApplySiteJson(const Json& site, StationConfig* config) {
  if (auto s = CheckSection(site, "site",
                            {"lat_deg", "lon_deg", "alt_m",
                             "x_axis_from_east_deg", "fit_from_gps"});
      !s)
    return s;
  auto lat = NumberField(site, "lat_deg", "site");
  auto lon = NumberField(site, "lon_deg", "site");
  if (!lat) return Unexpected{lat.error()};
  if (!lon) return Unexpected{lon.error()};
  config->site.origin.lat_deg = *lat;
  config->site.origin.lon_deg = *lon;
  if (site.contains("alt_m")) {
    auto alt = NumberField(site, "alt_m", "site");
    if (!alt) return Unexpected{alt.error()};
    config->site.origin.alt_m = *alt;
  }
  if (site.contains("x_axis_from_east_deg")) {
    auto h = NumberField(site, "x_axis_from_east_deg", "site");
    if (!h) return Unexpected{h.error()};
    config->site.x_axis_from_east_rad = *h * M_PI / 180.0;
  }
  if (site.contains("fit_from_gps")) {
    if (!site["fit_from_gps"].is_boolean()) {
      return MakeError("bad_config", "site.fit_from_gps must be true or false");
    }
    config->site_fit.enabled = site["fit_from_gps"].get<bool>();
  }
  if (auto frame = geo::LocalFrame::Create(config->site); !frame) {
    return MakeError("bad_config", frame.error().message);
  }
  return OkStatus();
}

Status ApplyGridJson(const Json& grid, StationConfig* config) {
  if (auto s = CheckSection(grid, "grid", {"resolution_m", "max_tiles"}); !s)
    return s;
  if (grid.contains("resolution_m")) {
    auto r = NumberField(grid, "resolution_m", "grid");
    if (!r) return Unexpected{r.error()};
    if (*r < 0.01 || *r > 1.0)
      return MakeError("bad_config", "grid.resolution_m must be 0.01..1");
    config->grid.resolution_m = *r;
  }
  if (grid.contains("max_tiles")) {
    auto t = NumberField(grid, "max_tiles", "grid");
    if (!t) return Unexpected{t.error()};
    if (*t < 1 || *t > 1e6)
      return MakeError("bad_config", "grid.max_tiles must be 1..1e6");
    config->grid.max_tiles = static_cast<int>(*t);
  }
  return OkStatus();
}

Status ApplySlamJson(const Json& slam, StationConfig* config) {
  if (auto s = CheckSection(slam, "slam",
                            {"enabled", "particles", "seed", "linear_update_m",
                             "angular_update_rad"});
      !s)
    return s;
  if (slam.contains("enabled")) {
    if (!slam["enabled"].is_boolean())
      return MakeError("bad_config", "slam.enabled must be true or false");
    config->slam_enabled = slam["enabled"].get<bool>();
  }
  mapping::RbpfOptions& o = config->slam.slam;
  if (auto st =
          ApplyRanged(slam, "slam",
                      {{"particles", 1, 500,
                        [&](double v) { o.particles = static_cast<int>(v); }},
                       {"seed", 0, 1e15,
                        [&](double v) { o.seed = static_cast<uint64_t>(v); }},
                       {"linear_update_m", 0.01, 10,
                        [&](double v) { o.linear_update_m = v; }},
                       {"angular_update_rad", 0.01, 3.2,
                        [&](double v) { o.angular_update_rad = v; }}});
      !st) {
    return st;
  }
  return OkStatus();
}

Status ApplyGasMapJson(const Json& gm, StationConfig* config) {
  if (auto s = CheckSection(
          gm, "gas_map",
          {"kernel_width_m", "cell_size_m", "recency_decay_per_s"});
      !s)
    return s;
  mapping::KernelDmvOptions k = config->gas_maps.kernel;
  if (auto st = ApplyRanged(
          gm, "gas_map",
          {{"kernel_width_m", 0.05, 50, Into(&k.kernel_width_m)},
           {"cell_size_m", 0.01, 10, Into(&k.cell_size_m)},
           {"recency_decay_per_s", 0, 1, Into(&k.recency_decay_per_s)}});
      !st) {
    return st;
  }
  // The same checks the map makes, now rather than at the first reading.
  if (auto map = mapping::KernelDmvMap::Create(k); !map) {
    return MakeError("bad_config", "gas_map: " + map.error().message);
  }
  config->gas_maps.kernel = k;
  return OkStatus();
}

Status ApplyGasSensorsJson(const Json& gs, StationConfig* config) {
  if (auto s = CheckSection(
          gs, "gas_sensors",
          {"calibration_interval_days", "bump_interval_hours",
           "bump_before_mission", "warm_up_s", "refuse_mission_when_flagged"});
      !s)
    return s;
  mapping::SensorPolicy& p = config->gas_sensors.policy;
  if (auto st = ApplyRanged(
          gs, "gas_sensors",
          {{"calibration_interval_days", 1, 3650,
            Into(&p.calibration_interval_days)},
           {"bump_interval_hours", 0, 24 * 365, Into(&p.bump_interval_hours)},
           {"warm_up_s", 0, 86400, Into(&p.warm_up_s)}});
      !st) {
    return st;
  }
  for (const char* key :
       {"bump_before_mission", "refuse_mission_when_flagged"}) {
    if (!gs.contains(key)) continue;
    if (!gs[key].is_boolean()) {
      return MakeError("bad_config", std::string("gas_sensors.") + key +
                                         " must be true or false");
    }
  }
  if (gs.contains("bump_before_mission")) {
    p.bump_before_mission = gs["bump_before_mission"].get<bool>();
  }
  if (gs.contains("refuse_mission_when_flagged")) {
    config->gas_sensors.refuse_mission_when_flagged =
        gs["refuse_mission_when_flagged"].get<bool>();
  }
  return OkStatus();
}

Status ApplyThresholdsJson(const Json& th, StationConfig* config) {
  if (!th.is_object())
    return MakeError("bad_config", "thresholds must be an object");
  for (auto it = th.begin(); it != th.end(); ++it) {
    const std::string where = "thresholds." + it.key();
    if (auto s = CheckSection(
            *it, where,
            {"unit", "a1", "a2", "idlh", "twa", "stel", "hysteresis_fraction"});
        !s) {
      return s;
    }
    mapping::GasThresholds t;
    t.gas = it.key();
    t.oxygen = it.key() == "O2";
    for (const auto& d : config->thresholds) {
      if (d.gas == t.gas) t = d;
    }
    if (it->contains("unit")) {
      if (!(*it)["unit"].is_string())
        return MakeError("bad_config", where + ".unit must be a string");
      t.unit = (*it)["unit"].get<std::string>();
    }
    if (!mapping::ConvertConcentration(1.0, t.unit, "ppm")) {
      return MakeError("bad_config", where + ".unit must be ppm, ppb or %vol");
    }
    for (const char* key : {"a1", "a2"}) {
      if (!it->contains(key)) {
        if (t.unit.empty() || (t.a1 == 0 && t.a2 == 0)) {
          return MakeError("bad_config",
                           where + "." + key + " is required for a new gas");
        }
        continue;
      }
      auto v = NumberField(*it, key, where);
      if (!v) return Unexpected{v.error()};
      (std::string(key) == "a1" ? t.a1 : t.a2) = *v;
    }
    if (it->contains("idlh")) {
      auto v = NumberField(*it, "idlh", where);
      if (!v) return Unexpected{v.error()};
      t.idlh = *v;
    }
    // Exposure limits (8 h TWA, 15 min STEL); null removes a default.
    for (const char* key : {"twa", "stel"}) {
      if (!it->contains(key)) continue;
      std::optional<double>& limit = std::string(key) == "twa" ? t.twa : t.stel;
      if ((*it)[key].is_null()) {
        limit.reset();
        continue;
      }
      auto v = NumberField(*it, key, where);
      if (!v) return Unexpected{v.error()};
      if (!(*v > 0))
        return MakeError("bad_config", where + "." + key + " must be above 0");
      limit = *v;
    }
    if (it->contains("hysteresis_fraction")) {
      auto v = NumberField(*it, "hysteresis_fraction", where);
      if (!v) return Unexpected{v.error()};
      if (*v < 0 || *v > 0.5)
        return MakeError("bad_config",
                         where + ".hysteresis_fraction must be 0..0.5");
      t.hysteresis_fraction = *v;
    }
    if (!t.oxygen && !(t.a1 < t.a2))
      return MakeError("bad_config", where + ": a1 must be below a2");
    if (t.idlh && *t.idlh <= t.a2)
      return MakeError("bad_config", where + ": idlh must be above a2");
    bool replaced = false;
    for (auto& d : config->thresholds) {
      if (d.gas == t.gas) {
        d = t;
        replaced = true;
      }
    }
    if (!replaced) config->thresholds.push_back(t);
  }
  return OkStatus();
}

}  // namespace canary::server::config_internal
