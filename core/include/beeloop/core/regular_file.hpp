#pragma once
/// Before a file is opened: is it one? A FIFO given where a file is read
/// blocks the open forever, a device reads without end, a directory reads as
/// nothing. stat(2) answers without blocking. Header-only, for every part
/// that reads a file a user names (images, LUTs, CSVs, scenes, models, masks).

#include <filesystem>
#include <optional>
#include <string>
#include <system_error>

namespace beeloop {

/// Why `path` cannot be read as a file ("no such file", "expected a regular
/// file, found a FIFO ..."), or nullopt when it is a regular file (or a link
/// to one).
[[nodiscard]] inline std::optional<std::string> NotARegularFile(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) {
    return "cannot look it up: " + ec.message();  // a name too long, a folder not searchable
  }
  if (!fs::exists(st)) return std::string("no such file");
  if (fs::is_regular_file(st)) return std::nullopt;
  if (fs::is_directory(st)) return std::string("expected a file, found a directory");
  if (fs::is_fifo(st)) {
    return std::string("expected a regular file, found a FIFO (reading a named pipe would block)");
  }
  if (fs::is_character_file(st) || fs::is_block_file(st)) {
    return std::string("expected a regular file, found a device");
  }
  if (fs::is_socket(st)) return std::string("expected a regular file, found a socket");
  return std::string("expected a regular file");
}

}  // namespace beeloop
