#pragma once
// Every engine option as JSON, for the provenance of the files compact and deform write: a file
// says with which numerics it was made, numbers as numbers.
#include <nlohmann/json.hpp>

#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics {

/// Every field of `o`, by its name in MechanicsOptions.
nlohmann::json to_json(const MechanicsOptions& o);
/// Every field of a compaction's options but the engine's (to_json(o.mechanics)) and the log hook.
nlohmann::json to_json(const CompactOptions& o);

}  // namespace granular::mechanics
