#pragma once
// Files that a reader sees either as they were or complete, whatever stops the writer (a kill,
// a full disk, a power loss): the bytes go to NAME.tmp.PID beside NAME, are fsync'ed and renamed
// over NAME, and the folder is fsync'ed so that the rename itself is on disk. Checkpoints, the
// final model and the run's config.json are written this way (docs/training.md, "Crash safety").
#include <cstddef>
#include <filesystem>
#include <span>
#include <vector>

namespace epc {

// Writes the concatenation of `parts` to `file`. An Error "<file>: <what>" (with the system's
// reason, e.g. "No space left on device") leaves `file` as it was and no temporary behind.
void write_file_atomically(const std::filesystem::path& file, const std::vector<std::span<const char>>& parts);

// Removes the temporaries (NAME.tmp.DIGITS) that a writer killed mid-write left in `dir`;
// returns how many. Call only while no other process writes into `dir`.
size_t remove_stale_temporaries(const std::filesystem::path& dir);

}  // namespace epc
