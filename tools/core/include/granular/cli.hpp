#pragma once
// The one command-line layer every tool uses: common flags, errors as `tool: message` on
// stderr, documented exit codes, provenance, logging and progress lines.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular/io.hpp"

namespace granular::cli {

/// Exit codes, the same for every tool (README "Exit codes").
enum ExitCode : int {
  kOk = 0,
  kRunFailed = 1,    // the run could not reach its goal (target unreachable, not converged with --strict)
  kUsage = 2,        // bad or contradictory options
  kBadInput = 3,     // an input file is missing, unreadable or invalid
  kOutputError = 4,  // the output exists (no --force), or cannot be written
  kInternal = 70,    // a bug: please report
};

/// Bad options found after parsing (out of range, contradictory). Exit code 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// The computation could not reach its goal. Exit code 1.
struct RunFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Flags every tool shares.
struct CommonOptions {
  std::filesystem::path out;
  std::optional<std::uint64_t> seed;
  int threads = 0;  // 0 = all cores
  std::string log_level = "info";
  bool force = false;
  double progress_every = 30.0;  // seconds between progress lines when stderr is not a terminal
};

enum class Want { kOut = 1, kSeed = 2, kThreads = 4 };
/// Adds --out, --force, --log-level, --version (always) and --seed / --threads when asked.
void add_common(CLI::App& app, CommonOptions& common, bool seed, bool threads);

/// Parse argv; --help and --version end the program through main_guard with exit 0.
void parse(CLI::App& app, int argc, char** argv);

/// Run a tool body, mapping every error to one stderr line `tool: message` and its exit code.
int main_guard(const std::string& tool, const std::function<int()>& body);

/// Provenance for an output written by `tool` from `parents`.
io::Provenance make_provenance(const std::string& tool, int argc, char** argv, const std::string& options_json,
                               const std::vector<std::string>& parents,
                               const std::vector<std::string>& parent_provenance = {});

/// Every option of a parsed command line with its effective value (given, or its default), by its
/// long name without dashes: numbers as JSON numbers, flags as booleans, an option without a
/// value as null. Kept generic so that an option added to a tool is recorded without more code.
nlohmann::json effective_options(const CLI::App& app);

/// Provenance whose options are `effective_options(app)` under "command_line_options", plus the
/// values the tool resolved from them (`resolved`: defaults that depend on the input, the engine's
/// whole option set).
io::Provenance make_provenance(const CLI::App& app, const std::string& tool, int argc, char** argv,
                               const nlohmann::json& resolved, const std::vector<std::string>& parents,
                               const std::vector<std::string>& parent_provenance = {});

/// The provenance of a file as one JSON string, to store in a child file.
std::string provenance_json(const io::Provenance& p);

/// Project version and git describe, stamped at build time.
const std::string& version();
const std::string& git_describe();

/// Remove the temporary files `.NAME.tmp.PID` that a killed writer (its PID gone) left next to
/// `out` (io::write_file's), before a --resume writes there again.
void remove_stale_temporaries(const std::filesystem::path& out);

/// Apply --threads (OpenMP); returns the count in use.
int set_threads(int requested);

enum class LogLevel { kQuiet = 0, kWarn = 1, kInfo = 2, kDebug = 3 };
void set_log_level(const std::string& name);  // throws UsageError on an unknown name
LogLevel log_level();
/// One log line `tool: message` on stderr if the level is enabled.
void log(LogLevel level, const std::string& message);
/// Seconds between progress lines when stderr is not a terminal (--progress-every).
void set_progress_period(double seconds);

/// Progress of a long run: a live line on a terminal, a line every `period` otherwise.
class Progress {
 public:
  /// `what` names the run and the unit of total (total <= 0: no known end, no time left shown);
  /// `unit` names what update()'s count counts.
  /// Lines come every --progress-every seconds (set_progress_period) when stderr is not a terminal.
  Progress(std::string what, double total, std::string unit = "steps");
  /// Report that `done` (in the units of total) is reached after `count` steps.
  void update(double done, long long count);
  /// Within a long step: the same line, when due, saying how long the current step has run.
  void tick();
  /// Name the stage the run is in (shown before the numbers; empty: none).
  void stage(std::string name);
  void finish();

 private:
  void print(std::chrono::steady_clock::time_point now, bool within_step);

  std::string what_;
  double total_;
  std::string unit_;
  std::chrono::duration<double> period_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_, step_start_;
  double done_ = 0.0;
  long long count_ = 0;
  std::string stage_;
  bool printed_ = false;
};

}  // namespace granular::cli
