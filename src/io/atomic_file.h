#pragma once
// Write-then-rename: every output file appears complete or not at all.
#include <filesystem>
#include <functional>
#include <string>

namespace pf {

// Calls write(tmp) with a temporary path in the destination's folder that keeps the extension (so
// format-by-extension writers work), then renames tmp to path. On any exception tmp is removed.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path&)>& write);
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

}  // namespace pf
