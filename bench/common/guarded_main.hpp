#pragma once
// The main() of a bench tool: a bad file or option is one line and exit 2, never an uncaught
// exception (--help included).
#include <cstdio>
#include <exception>

namespace granular::bench {

inline int guarded_main(const char* tool, int (*run)(int, char**), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return 2;
  }
}

}  // namespace granular::bench
