#include "granular/mechanics/diagnostics.hpp"

namespace granular::mechanics {
namespace {
DebugSink& sink() {
  static DebugSink s;
  return s;
}
std::function<void()>& beat() {
  static std::function<void()> b;
  return b;
}
}  // namespace

void set_heartbeat(std::function<void()> b) { beat() = std::move(b); }
void heartbeat() {
  if (beat()) beat()();
}
void set_debug_sink(DebugSink s) { sink() = std::move(s); }
bool debug_enabled() { return static_cast<bool>(sink()); }
void debug_line(const std::string& line) {
  if (sink()) sink()(line);
}

}  // namespace granular::mechanics
