#include "tools/sim/conditions.h"

#include <cmath>

namespace dub4::sim {

const std::vector<Condition>& conditions() {
  static const std::vector<Condition> all = [] {
    std::vector<Condition> v;
    Condition c;
    c = Condition{};
    c.name = "overcast";
    c.description = "overcast noon: even cloud deck, no shadows";
    c.sky_temperature_k = 6800;
    c.sky_irradiance = 16000;
    v.push_back(c);

    c = Condition{};
    c.name = "sunny-morning";
    c.description = "sunny morning: low sun in the east, long cast shadows";
    c.sun_elevation_deg = 14;
    c.sun_azimuth_deg = 95;
    c.sun_temperature_k = 4800;
    c.sun_irradiance = 60000;
    c.sky_temperature_k = 11000;
    c.sky_irradiance = 9000;
    c.clear_sky = true;
    v.push_back(c);

    c = Condition{};
    c.name = "sunny-afternoon";
    c.description = "sunny afternoon: high sun in the south-west, hard shadows";
    c.sun_elevation_deg = 42;
    c.sun_azimuth_deg = 215;
    c.sun_temperature_k = 5800;
    c.sun_irradiance = 90000;
    c.sky_temperature_k = 12000;
    c.sky_irradiance = 14000;
    c.clear_sky = true;
    v.push_back(c);

    c = Condition{};
    c.name = "dusk";
    c.description = "dusk: sun just set, dim blue sky, lamps and headlights on";
    c.sky_temperature_k = 9500;
    c.sky_irradiance = 60;
    c.clear_sky = true;
    c.horizon_glow = 0.8;
    c.sun_azimuth_deg = 290;
    c.sun_elevation_deg = -3;
    c.street_lamps = c.headlights = true;
    v.push_back(c);

    c = Condition{};
    c.name = "night";
    c.description = "night: street lamps (sodium and LED) and headlights only";
    c.sky_temperature_k = 3200;  // urban sky glow
    c.sky_irradiance = 0.3;
    c.street_lamps = c.headlights = true;
    v.push_back(c);

    c = Condition{};
    c.name = "rain";
    c.description = "rain: dark sky, wet road, drops and blur on the lens";
    c.sky_temperature_k = 7000;
    c.sky_irradiance = 5000;
    c.fog_visibility_m = 600;
    c.wet = c.rain_on_lens = true;
    c.headlights = true;
    v.push_back(c);

    c = Condition{};
    c.name = "fog";
    c.description = "fog: visibility about 70 m";
    c.sky_temperature_k = 6500;
    c.sky_irradiance = 9000;
    c.fog_visibility_m = 70;
    c.headlights = true;
    v.push_back(c);

    c = Condition{};
    c.name = "snow";
    c.description = "snow: on the ground and roofs, bare trees, grey sky";
    c.sky_temperature_k = 7200;
    c.sky_irradiance = 11000;
    c.fog_visibility_m = 900;
    c.snow = true;
    v.push_back(c);

    c = Condition{};
    c.name = "autumn";
    c.description = "autumn: soft low sun, foliage turned, leaves on the road";
    c.sun_elevation_deg = 24;
    c.sun_azimuth_deg = 160;
    c.sun_temperature_k = 5200;
    c.sun_irradiance = 35000;
    c.sky_temperature_k = 9000;
    c.sky_irradiance = 12000;
    c.autumn = true;
    v.push_back(c);
    return v;
  }();
  return all;
}

const Condition* find_condition(const std::string& name) {
  for (const auto& c : conditions())
    if (c.name == name) return &c;
  return nullptr;
}

double planck_relative(double wavelength_nm, double temperature_k) {
  const double c2 = 1.438777e-2;  // second radiation constant h c / k_B, m K
  auto planck = [&](double nm) {
    const double l = nm * 1e-9;
    return std::pow(l, -5.0) / std::expm1(c2 / (l * temperature_k));
  };
  return planck(wavelength_nm) / planck(540.0);
}

Eigen::Vector3d sun_direction(const Condition& c) {
  const double el = c.sun_elevation_deg * M_PI / 180, az = c.sun_azimuth_deg * M_PI / 180;
  return Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), -std::sin(el));
}

}  // namespace dub4::sim
