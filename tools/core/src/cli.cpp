#include "granular/cli.hpp"

#include <omp.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "granular/version.hpp"

namespace granular::cli {
namespace {

std::string g_tool = "granular";
LogLevel g_level = LogLevel::kInfo;
std::chrono::duration<double> g_progress_period{30.0};

// Thrown by parse() for --help/--version, caught by main_guard.
struct EarlyExit {
  int code;
};

std::string shell_quote(const std::string& a) {
  if (!a.empty() && a.find_first_of(" \t\n'\"\\$`*?[]{}()<>|&;") == std::string::npos) return a;
  std::string q = "'";
  for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

const std::string& version() {
  static const std::string v = kVersion;
  return v;
}
const std::string& git_describe() {
  static const std::string v = kGitDescribe;
  return v;
}

void add_common(CLI::App& app, CommonOptions& common, bool seed, bool threads) {
  app.add_option("--out,-o", common.out, "output file")->required();
  app.add_flag("--force", common.force, "replace an existing output file");
  app.add_option("--log-level", common.log_level, "quiet|warn|info|debug")->capture_default_str();
  if (seed) app.add_option("--seed", common.seed, "random seed (reproducible runs)");
  if (threads) app.add_option("--threads", common.threads, "threads (0 = all cores)")->capture_default_str();
  app.add_option("--progress-every", common.progress_every,
                 "seconds between progress lines on stderr when it is not a terminal")
      ->capture_default_str()
      ->check([](const std::string& v) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        return end && *end == '\0' && x > 0 && std::isfinite(x) ? std::string()
                                                                : v + ": must be a positive number of seconds";
      })
      ->each([](const std::string& v) { set_progress_period(std::stod(v)); });
  app.set_version_flag("--version", std::string(kVersion) + " (" + kGitDescribe + ")");
}

void parse(CLI::App& app, int argc, char** argv) {
  // A repeated single-valued option takes its last value, as in most Unix tools (so a script can
  // append an override to a default command line).
  for (CLI::Option* o : app.get_options())
    if (o->get_items_expected_max() == 1 && o->get_type_size() == 1)
      o->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    throw EarlyExit{kOk};
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    throw EarlyExit{kOk};
  } catch (const CLI::CallForVersion&) {
    std::cout << app.get_name() << " " << app.version() << "\n";
    throw EarlyExit{kOk};
  } catch (const CLI::ParseError& e) {
    // What the parser could not place is named first, whatever else is wrong: CLI11 checks the
    // required options before it reports leftovers, and lists leftovers in reverse order.
    const std::vector<std::string> left = app.remaining();
    for (const std::string& a : left)
      if (a.size() > 1 && a[0] == '-' && !(a[1] >= '0' && a[1] <= '9'))
        throw UsageError("unknown option " + a.substr(0, a.find('=')) + " (see --help)");
    if (!left.empty()) throw UsageError("unexpected argument " + left.front() + " (see --help)");
    throw UsageError(std::string(e.what()) + " (see --help)");
  }
}

int main_guard(const std::string& tool, const std::function<int()>& body) {
  g_tool = tool;
  auto fail = [&](int code, const std::string& msg) {
    std::cerr << tool << ": " << msg << "\n";
    return code;
  };
  try {
    return body();
  } catch (const EarlyExit& e) {
    return e.code;
  } catch (const UsageError& e) {
    return fail(kUsage, e.what());
  } catch (const io::InputError& e) {
    return fail(kBadInput, e.what());
  } catch (const io::OutputError& e) {
    return fail(kOutputError, e.what());
  } catch (const RunFailed& e) {
    return fail(kRunFailed, e.what());
  } catch (const std::invalid_argument& e) {
    return fail(kUsage, e.what());
  } catch (const std::bad_alloc&) {
    return fail(kRunFailed, "out of memory");
  } catch (const std::exception& e) {
    return fail(kInternal, std::string("internal error: ") + e.what());
  }
}

io::Provenance make_provenance(const std::string& tool, int argc, char** argv, const std::string& options_json,
                               const std::vector<std::string>& parents,
                               const std::vector<std::string>& parent_provenance) {
  io::Provenance p;
  p.tool = tool;
  p.version = kVersion;
  p.git_describe = kGitDescribe;
  std::string cmd;
  for (int k = 0; k < argc; ++k) cmd += (k ? " " : "") + shell_quote(argv[k]);
  p.command_line = cmd;
  p.options_json = options_json;
  p.parents = parents;
  p.parent_provenance = parent_provenance;
  return p;
}

namespace {
// A command-line value as JSON: a number if the whole text is one (finite), a boolean for
// true/false, else the text.
nlohmann::json json_value(const std::string& text) {
  if (text == "true") return true;
  if (text == "false") return false;
  if (!text.empty()) {
    const char* b = text.c_str();
    char* e = nullptr;
    errno = 0;
    const long long i = std::strtoll(b, &e, 10);
    if (e && *e == '\0' && errno == 0) return i;
    errno = 0;
    const double d = std::strtod(b, &e);
    if (e && *e == '\0' && errno == 0 && std::isfinite(d)) return d;
  }
  return text;
}
}  // namespace

nlohmann::json effective_options(const CLI::App& app) {
  nlohmann::json j = nlohmann::json::object();
  for (const CLI::Option* o : app.get_options()) {
    const std::string name = o->get_single_name();
    if (name == "help" || name == "help-all" || name == "version") continue;
    if (o->get_expected_max() == 0) {  // a flag
      j[name] = o->count() > 0 && o->as<bool>();
      continue;
    }
    std::vector<std::string> values = o->count() ? o->reduced_results() : std::vector<std::string>{};
    if (values.empty() && !o->get_default_str().empty()) values = {o->get_default_str()};
    if (values.empty()) {
      j[name] = nullptr;
    } else if (o->get_items_expected_max() == 1) {
      j[name] = json_value(values.back());
    } else {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& v : values) a.push_back(json_value(v));
      j[name] = a;
    }
  }
  return j;
}

io::Provenance make_provenance(const CLI::App& app, const std::string& tool, int argc, char** argv,
                               const nlohmann::json& resolved, const std::vector<std::string>& parents,
                               const std::vector<std::string>& parent_provenance) {
  nlohmann::json j = resolved.is_object() ? resolved : nlohmann::json::object();
  j["command_line_options"] = effective_options(app);
  return make_provenance(tool, argc, argv, j.dump(), parents, parent_provenance);
}

std::string provenance_json(const io::Provenance& p) {
  nlohmann::json j;
  j["tool"] = p.tool;
  j["version"] = p.version;
  j["git_describe"] = p.git_describe;
  j["command_line"] = p.command_line;
  j["options"] = nlohmann::json::parse(p.options_json.empty() ? "{}" : p.options_json, nullptr, false);
  j["parents"] = p.parents;
  nlohmann::json pp = nlohmann::json::array();
  for (const auto& s : p.parent_provenance) pp.push_back(nlohmann::json::parse(s, nullptr, false));
  j["parent_provenance"] = pp;
  return j.dump();
}

void remove_stale_temporaries(const std::filesystem::path& out) {
  namespace fs = std::filesystem;
  const fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  const std::string prefix = "." + out.filename().string() + ".tmp.";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string pid = name.substr(prefix.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (!fs::exists("/proc/" + pid, ec)) fs::remove(e.path(), ec);
  }
}

int set_threads(int requested) {
  if (requested < 0) throw UsageError("--threads " + std::to_string(requested) + ": must be >= 0");
  if (requested > 0) omp_set_num_threads(requested);
  return requested > 0 ? requested : omp_get_max_threads();
}

void set_progress_period(double seconds) { g_progress_period = std::chrono::duration<double>(seconds); }

void set_log_level(const std::string& name) {
  if (name == "quiet") g_level = LogLevel::kQuiet;
  else if (name == "warn") g_level = LogLevel::kWarn;
  else if (name == "info") g_level = LogLevel::kInfo;
  else if (name == "debug") g_level = LogLevel::kDebug;
  else throw UsageError("--log-level " + name + ": expected quiet|warn|info|debug");
}
LogLevel log_level() { return g_level; }

void log(LogLevel level, const std::string& message) {
  if (static_cast<int>(level) <= static_cast<int>(g_level) && level != LogLevel::kQuiet)
    std::cerr << g_tool << ": " << message << "\n";
}

Progress::Progress(std::string what, double total, std::string unit)
    : what_(std::move(what)),
      total_(total),
      unit_(std::move(unit)),
      period_(g_progress_period),
      tty_(isatty(STDERR_FILENO) != 0) {
  start_ = last_ = step_start_ = std::chrono::steady_clock::now();
}

void Progress::update(double done, long long count) {
  const auto now = std::chrono::steady_clock::now();
  done_ = done;
  count_ = count;
  step_start_ = now;
  print(now, false);
}

void Progress::tick() { print(std::chrono::steady_clock::now(), true); }

void Progress::stage(std::string name) { stage_ = std::move(name); }

void Progress::print(std::chrono::steady_clock::time_point now, bool within_step) {
  if (g_level < LogLevel::kInfo) return;
  if (tty_ ? (now - last_) < std::chrono::milliseconds(200) : (now - last_) < period_) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? count_ / elapsed : 0.0;
  const double frac = total_ > 0 ? done_ / total_ : 0.0;
  const double left = frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
  char buf[384];
  int k = std::snprintf(buf, sizeof buf, "%s %.4g", what_.c_str(), done_);
  if (total_ > 0) k += std::snprintf(buf + k, sizeof buf - k, " of %.4g (%.1f%%)", total_, 100.0 * frac);
  if (!stage_.empty()) k += std::snprintf(buf + k, sizeof buf - k, " (%s)", stage_.c_str());
  k += std::snprintf(buf + k, sizeof buf - k, ", %lld %s, %.3g/s, ", count_, unit_.c_str(), rate);
  if (frac > 0) k += std::snprintf(buf + k, sizeof buf - k, "%.0f s left", left);
  else k += std::snprintf(buf + k, sizeof buf - k, "%.0f s so far", elapsed);
  const double step_s = std::chrono::duration<double>(now - step_start_).count();
  if (within_step && step_s >= 1.0 && k > 0 && k < static_cast<int>(sizeof buf))
    std::snprintf(buf + k, sizeof buf - k, " (the next one under way for %.0f s)", step_s);
  if (tty_) {
    std::cerr << "\r" << g_tool << ": " << buf << "   " << std::flush;
    printed_ = true;
  } else {
    std::cerr << g_tool << ": " << buf << "\n";
  }
}

void Progress::finish() {
  if (tty_ && printed_) std::cerr << "\n";
  printed_ = false;
}

}  // namespace granular::cli
