#include "hcp/core/logging.h"

#include <spdlog/details/os.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/dist_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <utility>

#include "hcp/core/error.h"

namespace hcp {
namespace {

std::shared_ptr<spdlog::sinks::dist_sink_mt>& sinks() {
  static auto dist = std::make_shared<spdlog::sinks::dist_sink_mt>();
  return dist;
}

// Passes on the messages of one thread only (ScopedLogFile's this_thread_only).
class ThreadFilterSink : public spdlog::sinks::sink {
 public:
  explicit ThreadFilterSink(std::shared_ptr<spdlog::sinks::sink> inner)
      : inner_(std::move(inner)), thread_(spdlog::details::os::thread_id()) {}
  void log(const spdlog::details::log_msg& msg) override {
    if (msg.thread_id == thread_) inner_->log(msg);
  }
  void flush() override { inner_->flush(); }
  void set_pattern(const std::string& pattern) override { inner_->set_pattern(pattern); }
  void set_formatter(std::unique_ptr<spdlog::formatter> formatter) override {
    inner_->set_formatter(std::move(formatter));
  }

 private:
  std::shared_ptr<spdlog::sinks::sink> inner_;
  std::size_t thread_;
};

}  // namespace

void init_logging(const std::string& level) {
  const spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") {
    throw UsageError("unknown log level '" + level + "' (trace, debug, info, warn, error, off)");
  }
  auto& dist = sinks();
  dist->set_sinks({});
  auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  console->set_pattern("[%H:%M:%S] %^%l%$ %v");
  dist->add_sink(console);
  auto logger = std::make_shared<spdlog::logger>("hcp", dist);
  logger->set_level(parsed);
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

void log_to_file(const std::filesystem::path& path) {
  try {
    auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path.string(), false);
    file->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
    sinks()->add_sink(file);
  } catch (const spdlog::spdlog_ex& e) {
    throw Error("cannot open log file '" + path.string() + "': " + e.what());
  }
}

ScopedLogFile::ScopedLogFile(const std::filesystem::path& path, bool this_thread_only) {
  try {
    auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path.string(), false);
    file->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
    std::shared_ptr<spdlog::sinks::sink> sink = file;
    if (this_thread_only) sink = std::make_shared<ThreadFilterSink>(file);
    sinks()->add_sink(sink);
    sink_ = sink;
  } catch (const spdlog::spdlog_ex& e) {
    throw Error("cannot open log file '" + path.string() + "': " + e.what());
  }
}

ScopedLogFile::~ScopedLogFile() {
  auto sink = std::static_pointer_cast<spdlog::sinks::sink>(sink_);
  if (!sink) return;
  sink->flush();
  sinks()->remove_sink(sink);
}

void close_log_files() {
  auto& dist = sinks();
  dist->flush();
  std::vector<std::shared_ptr<spdlog::sinks::sink>> keep;
  for (const auto& sink : dist->sinks()) {
    if (!std::dynamic_pointer_cast<spdlog::sinks::basic_file_sink_mt>(sink)) keep.push_back(sink);
  }
  dist->set_sinks(keep);
}

}  // namespace hcp
