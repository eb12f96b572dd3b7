#pragma once
// Write-then-rename: every output file appears complete or not at all, even when the process is
// interrupted (SIGINT, SIGTERM: see remove_temporaries_on_signal).
#include <filesystem>
#include <functional>
#include <string>

namespace pf {

// Calls write(tmp) with a temporary path in the destination's folder that keeps the extension (so
// format-by-extension writers work), then renames tmp to path. On any exception tmp is removed.
// While write runs, tmp is listed in a registry the signal handler below empties.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path&)>& write);
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

// Installs handlers for SIGINT and SIGTERM that delete every temporary file write_atomically has
// open at that moment and then die of the same signal (so the exit status still says "interrupted").
// The executables call it first thing in main.
void remove_temporaries_on_signal();

}  // namespace pf
