#include "granular/mechanics/diagnostics.hpp"

namespace granular::mechanics {
namespace {
DebugSink& sink() {
  static DebugSink s;
  return s;
}
}  // namespace

void set_debug_sink(DebugSink s) { sink() = std::move(s); }
bool debug_enabled() { return static_cast<bool>(sink()); }
void debug_line(const std::string& line) {
  if (sink()) sink()(line);
}

}  // namespace granular::mechanics
