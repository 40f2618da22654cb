#pragma once
// The engine's debug output: FIRE's progress and summaries, Newton's iterations and the particle
// that blocks convergence. Off unless a sink is set; the tools set one for `--log-level debug`.
// And its heartbeat: called every few FIRE steps and every Newton iteration, so that a tool can
// say where a long increment stands (its progress line) while the increment runs.
// Process-wide, as logging is; neither changes any result.
#include <functional>
#include <string>

namespace granular::mechanics {

using DebugSink = std::function<void(const std::string&)>;
/// Where the engine's debug lines go (an empty function: nowhere, the default).
void set_debug_sink(DebugSink sink);
bool debug_enabled();
/// One debug line (nothing when no sink is set).
void debug_line(const std::string& line);

/// Called often from within the engine's loops (an empty function: nothing, the default). Keep
/// it cheap: it runs every 64 FIRE steps.
void set_heartbeat(std::function<void()> beat);
void heartbeat();
/// A heartbeat for the lifetime of a scope (the function it calls may refer to the scope's locals).
struct ScopedHeartbeat {
  explicit ScopedHeartbeat(std::function<void()> beat) { set_heartbeat(std::move(beat)); }
  ~ScopedHeartbeat() { set_heartbeat({}); }
  ScopedHeartbeat(const ScopedHeartbeat&) = delete;
  ScopedHeartbeat& operator=(const ScopedHeartbeat&) = delete;
};

}  // namespace granular::mechanics
