// Atomic artifact writes: every file the project produces (configs, checkpoints, datasets,
// tables, figures) goes through here, so that a crash or a throwing writer never leaves a
// half-written file under the final name. Protocol: write a temporary file in the same folder,
// flush and fsync it, then rename it over the target (atomic on POSIX file systems).
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string_view>

namespace hcp {

/// Writes `target` through a stream. If `write` throws, the temporary file is removed, any
/// previous `target` is left untouched, and the exception propagates.
void write_file_atomic(const std::filesystem::path& target,
                       const std::function<void(std::ostream&)>& write);

/// Convenience overload for text or bytes already in memory.
void write_file_atomic(const std::filesystem::path& target, std::string_view contents);

/// For libraries that write by path (HDF5, torch::save, cv::imwrite): `write` receives a
/// temporary path in the target's folder (keeping the target's extension, which some writers
/// use to pick a format) and must create that file. Same guarantees as above.
void write_path_atomic(const std::filesystem::path& target,
                       const std::function<void(const std::filesystem::path& temporary)>& write);

/// For writers that cannot survive a failed write, LibTorch's zip writer above all: on a short
/// write it throws, then throws again from its destructor, and the process terminates. The stream
/// `write` gets never fails: the first error (EFBIG past `ulimit -f`, ENOSPC on a full disk) is
/// remembered, later bytes are dropped, and once `write` returns it is thrown as one hcp::Error
/// naming the target. Same guarantees as above: the temporary file is removed and any previous
/// `target` is left untouched.
void write_stream_atomic(const std::filesystem::path& target,
                         const std::function<void(std::ostream&)>& write);

/// Removes the temporary files of the writers above, below `folder`, that a process killed before
/// it could clean up left behind (".name.tmp-<pid>-<n>.ext" whose <pid> is not running). Files of
/// a running process, this one included, are kept. Returns how many were removed.
int remove_stale_temporaries(const std::filesystem::path& folder);

}  // namespace hcp
