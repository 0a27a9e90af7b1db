// libFuzzer target: the intensity LUT file reader (IntensityLut::Deserialize,
// sensors/src/intensity_lut.cpp; IntensityLut::Load reads the file and calls it).
//
// A LUT file is 32 MiB of table between a header and a checksum, far past what
// a fuzzer mutates usefully, so the first byte picks one of two shapes:
//   even: the rest is the whole file image: magic, version, lengths and
//         truncation checks (no input is ever long enough to pass the size check);
//   odd:  the next two bytes are a table entry (little-endian) and the rest is
//         the header with its sensor mode and provenance; the target appends a
//         table of that entry (after the zero padding of version 3) and the
//         right checksum (XXH3-64, or FNV-1a 64 below version 3), so the checks after the
//         checksum (the entry range, the constructor's limits) are reached.
// Documented outcome: std::runtime_error (Deserialize's only error type).
// Findings: any other exception, a crash or sanitizer report, and a version 3
// file that loads but does not serialize back to the same bytes.

#include <xxhash.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <vector>

#include "beeloop/sensors/fnv1a.hpp"
#include "beeloop/sensors/intensity_lut.hpp"
#include "fuzz_support.hpp"

namespace sensors = beeloop::sensors;

namespace {

constexpr std::size_t kTableBytes = sensors::IntensityLut::kEntryCount * 2;
constexpr std::size_t kChecksumBytes = 8;

// Reused between inputs: a fresh 32 MiB buffer per input would cost more than the parse.
std::vector<std::uint8_t>& Image() {
  static std::vector<std::uint8_t> image;
  return image;
}

// No coverage instrumentation: its per-byte loops are the harness, not the
// parser, and traced comparisons made them most of an input's time.
__attribute__((no_sanitize("coverage"))) std::span<const std::uint8_t> CompleteImage(
    const std::uint8_t* head, std::size_t head_size, std::uint16_t entry) {
  std::vector<std::uint8_t>& image = Image();
  std::uint32_t version = 0;
  if (head_size >= 12) std::memcpy(&version, head + 8, 4);  // little-endian hosts only
  // Version 3 pads the header to a multiple of 64 bytes before the table.
  const std::size_t table_start = version >= 3 ? (head_size + 63) / 64 * 64 : head_size;
  const std::size_t table_end = table_start + kTableBytes;
  image.resize(table_end + kChecksumBytes);
  std::copy_n(head, head_size, image.data());
  std::fill(image.begin() + static_cast<std::ptrdiff_t>(head_size),
            image.begin() + static_cast<std::ptrdiff_t>(table_start), std::uint8_t{0});
  for (std::size_t i = table_start; i < table_end; i += 2) {
    image[i] = static_cast<std::uint8_t>(entry);
    image[i + 1] = static_cast<std::uint8_t>(entry >> 8);
  }
  const std::uint64_t checksum = version >= 3
                                     ? XXH3_64bits(image.data(), table_end)
                                     : sensors::Fnv1a64Of(std::span(image.data(), table_end));
  for (int i = 0; i < 8; ++i) image[table_end + i] = static_cast<std::uint8_t>(checksum >> (8 * i));
  return image;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::span<const std::uint8_t> bytes;
  if ((data[0] & 1) == 0) {
    bytes = std::span(data + 1, size - 1);
  } else {
    if (size < 3) return 0;
    const auto entry = static_cast<std::uint16_t>(data[1] | (data[2] << 8));
    bytes = CompleteImage(data + 3, size - 3, entry);
  }
  std::vector<std::uint8_t> written;
  try {
    const sensors::IntensityLut lut = sensors::IntensityLut::Deserialize(bytes, "fuzz.lut");
    written = lut.Serialize();
  } catch (const std::runtime_error&) {
    return 0;
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);
  }
  // Version 3 is what Serialize writes: a file it accepted must come back byte for byte.
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);  // little-endian hosts only, as the table copy
  if (version == sensors::IntensityLut::kFormatVersion &&
      !std::equal(written.begin(), written.end(), bytes.begin(), bytes.end())) {
    beeloop::fuzz::Finding("an accepted version 3 LUT serializes to other bytes");
  }
  return 0;
}
