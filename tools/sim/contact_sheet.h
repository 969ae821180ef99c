#pragma once
// One picture of the same places under every condition, for people to look at.
#include <string>

#include "hal/log/status.h"
#include "tools/sim/world.h"

namespace dub4::sim {

// Rows are places along the route, columns the conditions in conditions() order, each labelled.
// Logs are linear; the sheet is gamma-encoded (1/2.2) for display only.
hal::Status write_contact_sheet(const std::string& png_path, const WorldParams& world, int places = 4);

}  // namespace dub4::sim
