#pragma once
/// Results are written atomically: to a temporary file in the same folder,
/// flushed to disk, then renamed over the target. A killed run never leaves a
/// half-written file under the final name.

#include <filesystem>
#include <string_view>

namespace beeloop {

/// Write `contents` to `path` atomically. Throws Error on failure.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

}  // namespace beeloop
