#pragma once
// The engine's debug output: FIRE's progress and summaries, Newton's iterations and the particle
// that blocks convergence. Off unless a sink is set; the tools set one for `--log-level debug`.
// Process-wide, as logging is; it changes no result.
#include <functional>
#include <string>

namespace granular::mechanics {

using DebugSink = std::function<void(const std::string&)>;
/// Where the engine's debug lines go (an empty function: nowhere, the default).
void set_debug_sink(DebugSink sink);
bool debug_enabled();
/// One debug line (nothing when no sink is set).
void debug_line(const std::string& line);

}  // namespace granular::mechanics
