#pragma once
// Named weather and lighting presets. Light sources are black bodies: each is a colour temperature and
// an irradiance (lux-like units, measured in the 540 nm channel); the other channels follow Planck's law.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace dub4::sim {

struct Condition {
  std::string name, description;
  // Direct sun (none when sun_irradiance == 0).
  double sun_elevation_deg = 40, sun_azimuth_deg = 200;  // azimuth from north (+x) towards east (+y)
  double sun_temperature_k = 5800, sun_irradiance = 0;   // on a surface facing the sun
  // Diffuse skylight on an upward surface; also sets how bright the sky looks.
  double sky_temperature_k = 6500, sky_irradiance = 15000;
  bool clear_sky = false;      // blue gradient with a few clouds, else an even cloud deck
  double horizon_glow = 0;     // dusk: warm glow towards the sun's azimuth (fraction of sky radiance)
  // Artificial light.
  bool street_lamps = false, headlights = false;
  double lamp_intensity_cd = 1500, headlight_intensity_cd = 15000;
  // Atmosphere and surfaces.
  double fog_visibility_m = 0;  // meteorological visibility; 0 = none
  bool wet = false, rain_on_lens = false, snow = false, autumn = false;
  // Camera.
  double noise_scale = 1.0;     // multiplies the sensor noise model (rain: extra blur only)
};

const std::vector<Condition>& conditions();
// Null if unknown.
const Condition* find_condition(const std::string& name);

// Relative spectral radiance of a black body at wavelength (nm), normalised to 1 at 540 nm.
double planck_relative(double wavelength_nm, double temperature_k);

// Unit vector towards the sun in the world frame (x north, y east, z down).
Eigen::Vector3d sun_direction(const Condition& c);

}  // namespace dub4::sim
