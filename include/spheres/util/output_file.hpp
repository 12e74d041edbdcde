// Creating an output file safely: telemetry, summaries and raw logs are only
// ever written into files this run created. O_CREAT | O_EXCL | O_NOFOLLOW refuses a name that
// already exists — a stale file of an earlier run, or a symlink planted to make the run
// overwrite its target — instead of following or truncating it.
#pragma once

#include <cstdio>
#include <string>

namespace spheres::util {

/// Creates `path` (mode 0644 less the umask) and returns it as a buffered stdio stream for
/// writing. Throws std::runtime_error "cannot create PATH: reason" when the name exists (also as
/// a symlink), the folder is missing or not writable, or the name is too long.
std::FILE* create_new_file(const std::string& path);

/// Opens `path` for writing, created or truncated, but never through a symlink (O_NOFOLLOW): for
/// files whose name a process owns in a folder it shares with others (the HIL's raw logs, one per
/// process, in one --record folder), where a stale file of an earlier session is replaced.
std::FILE* open_replacing(const std::string& path);

/// Writes `text` to a new file `path` in one go, through `path`.tmp renamed over `path` at the
/// end: a reader never sees half a file, and an existing `path` (a symlink too) is replaced, never
/// followed. Every write, flush and close is checked; failure throws naming the file.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace spheres::util
