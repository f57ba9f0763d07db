// hcp: one binary, one subcommand per task. Exit codes: 0 success, 2 usage or configuration
// error, 1 runtime error. Every error is one line on stderr.
#include <c10/util/Exception.h>

#include <csignal>
#include <iostream>
#include <stdexcept>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/numerics.h"
#include "hcp/core/text.h"
#include "hcp/core/version.h"
#include "hcp/models/cpu_isa.h"

namespace {

int report(const std::string& message, int code) {
  std::cerr << "hcp: error: " << hcp::one_line(message) << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // Past a file-size limit (ulimit -f) a write fails with EFBIG instead of SIGXFSZ killing the
  // process, so the atomic writers remove their temporary file and the error is one line.
  std::signal(SIGXFSZ, SIG_IGN);
  hcp::cli::set_command_line(argc, argv);
  hcp::allow_numerics_reexec(argc, argv);  // runtime.numerics: portable may start hcp again
  CLI::App app{"hcp " HCP_VERSION
               ": Hybrid Consistency Policy - diffusion teachers, consistency students, and the "
               "hybrid SDE-prefix + one-jump sampler for robot policies",
               "hcp"};
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  app.set_version_flag("--version", HCP_VERSION);
  app.require_subcommand(0, 1);

  hcp::cli::Commands commands;
#ifdef HCP_WITH_HDF5
  hcp::cli::add_run_command(app, commands);  // the pipeline trains: it needs datasets (HDF5)
#endif
  hcp::cli::add_config_command(app, commands);
  hcp::cli::add_version_command(app, commands);
#ifdef HCP_WITH_HDF5
  hcp::cli::add_collect_command(app, commands);
  hcp::cli::add_train_command(app, commands);
  hcp::cli::add_distill_command(app, commands);
  hcp::cli::add_bench_command(app, commands);
  hcp::cli::add_eval_command(app, commands);
  hcp::cli::add_export_command(app, commands);
  hcp::cli::add_switch_time_command(app, commands);
  hcp::cli::add_import_command(app, commands);
  hcp::cli::add_info_command(app, commands);
  hcp::cli::add_replay_command(app, commands);
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return report(std::string(e.what()) + " (see hcp --help)", 2);
  }

  try {
    hcp::init_logging(log_level);
    try {
      (void)hcp::models::cpu_isa();  // a bad HCP_MAX_CPU_ISA: one line before any work
    } catch (const std::invalid_argument& e) {
      return report(e.what(), 2);
    }
    for (const auto& command : commands) {
      if (command.app->parsed()) return command.run();
    }
    std::cout << app.help();
    return 0;
  } catch (const hcp::Error& e) {
    return report(e.what(), e.exit_code());
  } catch (const c10::Error& e) {
    return report(std::string("LibTorch: ") + e.what_without_backtrace(), 1);
  } catch (const std::bad_alloc&) {
    return report("out of memory", 1);
  } catch (const std::exception& e) {
    return report(e.what(), 1);
  } catch (...) {
    return report("unknown error", 1);
  }
}
