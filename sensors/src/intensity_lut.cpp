#include "beeloop/sensors/intensity_lut.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "beeloop/core/regular_file.hpp"
#include "beeloop/sensors/fnv1a.hpp"

namespace beeloop::sensors {
namespace {

// "BEELUT" then CR LF, so a text-mode copy that rewrites line ends breaks the magic.
constexpr std::array<std::uint8_t, 8> kMagic = {'B', 'E', 'E', 'L', 'U', 'T', '\r', '\n'};
// Version 1: magic, version, type, dims, samples, provenance length (36 B).
// Version 2 adds the capture time (int64) and the sensor-mode length (48 B).
// Version 3 pads with zeros after the provenance to a multiple of kTableAlignment
// (so a mapped file's table is aligned) and checksums with XXH3-64.
constexpr std::size_t kFixedHeaderBytesV1 = 36;
constexpr std::size_t kFixedHeaderBytes = 48;
constexpr std::size_t kChecksumBytes = 8;
constexpr std::size_t kTableAlignment = 64;
constexpr std::size_t kTableBytes = IntensityLut::kEntryCount * 2;
// The checksum of bytes [0, n) of a file of `version`.
std::uint64_t ChecksumOf(std::uint32_t version, std::span<const std::uint8_t> bytes) {
  return version >= 3 ? XXH3_64bits(bytes.data(), bytes.size()) : Fnv1a64Of(bytes);
}
// Zero bytes between the provenance (ending at `offset`) and the table.
std::size_t PaddingBytes(std::uint32_t version, std::size_t offset) {
  return version >= 3 ? (kTableAlignment - offset % kTableAlignment) % kTableAlignment : 0;
}
const char* ChecksumName(std::uint32_t version) { return version >= 3 ? "XXH3-64" : "FNV-1a 64"; }

constexpr std::uint32_t kNoLabel = std::numeric_limits<std::uint32_t>::max();

// Little-endian writers into a buffer sized up front (no push_back: GCC 12
// reports false -Wstringop-overflow on growing vectors of bytes).
std::uint8_t* PutU32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) *p++ = static_cast<std::uint8_t>(v >> (8 * i));
  return p;
}
std::uint8_t* PutU64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) *p++ = static_cast<std::uint8_t>(v >> (8 * i));
  return p;
}
std::uint32_t GetU32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) |
         (std::uint32_t{p[3]} << 24);
}
std::uint64_t GetU64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::string Hex(std::span<const std::uint8_t> bytes) {
  std::ostringstream s;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i != 0) s << ' ';
    constexpr const char* kDigits = "0123456789abcdef";
    s << kDigits[bytes[i] >> 4] << kDigits[bytes[i] & 0xF];
  }
  return s.str();
}
std::string Hex64(std::uint64_t v) {
  std::ostringstream s;
  s << "0x" << std::hex << v;
  return s.str();
}

[[noreturn]] void Fail(const std::string& source, const std::string& what) {
  throw std::runtime_error("IntensityLut: '" + source + "': " + what);
}

// One line of the separable exact distance transform.
//
// Every labelled position q on the line carries a parabola
//   key_q(x) = K * ((x - q)^2 + D(q)) + label(q),
// where D(q) is the squared distance from voxel q to its sample and K is the
// number of samples (> every label). At integer x, comparing keys compares the
// squared distance first and the label second, because distances are integers
// and label < K; so the lower envelope at integer x is the nearest sample with
// the lowest index among ties, and no two keys are ever equal at an integer.
// Intersections are rationals num/den compared exactly in 128-bit integers.
class LineTransform {
 public:
  explicit LineTransform(std::span<const CalibrationSample> samples)
      : samples_(samples), k_(static_cast<std::int64_t>(samples.size())) {}

  // labels: in/out, 256 entries; fixed_a/fixed_b: the two coordinates that
  // are constant along the line; axis: which coordinate varies (0 r, 1 g, 2 b).
  void Run(std::uint32_t* labels, int axis, int fixed0, int fixed1) {
    int top = -1;
    for (int q = 0; q < 256; ++q) {
      const std::uint32_t label = labels[q];
      if (label == kNoLabel) continue;
      const std::int64_t height = k_ * SquaredDistance(label, axis, q, fixed0, fixed1) + label;
      const std::int64_t a_q = height + k_ * q * q;
      std::int64_t num = 0;
      std::int64_t den = 1;
      while (top >= 0) {
        num = a_q - a_[top];
        den = 2 * k_ * (q - v_[top]);
        // The new parabola takes over at num/den; if that is not to the right
        // of where v_[top] took over, v_[top] is nowhere lowest: drop it.
        if (top > 0 && static_cast<Wide>(num) * zden_[top] <= static_cast<Wide>(znum_[top]) * den) {
          --top;
          continue;
        }
        break;
      }
      ++top;
      v_[top] = q;
      a_[top] = a_q;
      lab_[top] = label;
      znum_[top] = num;
      zden_[top] = den;
    }
    if (top < 0) return;
    int k = 0;
    for (int x = 0; x < 256; ++x) {
      while (k < top && znum_[k + 1] < static_cast<std::int64_t>(x) * zden_[k + 1]) ++k;
      labels[x] = lab_[k];
    }
  }

 private:
  __extension__ typedef __int128 Wide;

  std::int64_t SquaredDistance(std::uint32_t label, int axis, int q, int fixed0, int fixed1) const {
    const CalibrationSample& s = samples_[label];
    int c[3];
    // The fixed coordinates keep their r, g, b order around the varying one.
    if (axis == 0) {
      c[0] = q, c[1] = fixed0, c[2] = fixed1;
    } else if (axis == 1) {
      c[0] = fixed0, c[1] = q, c[2] = fixed1;
    } else {
      c[0] = fixed0, c[1] = fixed1, c[2] = q;
    }
    const std::int64_t dr = c[0] - s.r;
    const std::int64_t dg = c[1] - s.g;
    const std::int64_t db = c[2] - s.b;
    return dr * dr + dg * dg + db * db;
  }

  std::span<const CalibrationSample> samples_;
  std::int64_t k_;
  std::array<int, 256> v_{};
  std::array<std::int64_t, 256> a_{};
  std::array<std::uint32_t, 256> lab_{};
  std::array<std::int64_t, 256> znum_{};
  std::array<std::int64_t, 256> zden_{};
};

std::string ColourText(const CalibrationSample& s) {
  std::ostringstream text;
  text << '(' << int{s.r} << ", " << int{s.g} << ", " << int{s.b} << ')';
  return text.str();
}

}  // namespace

std::uint16_t QuantizeResponse(double response_codes) {
  if (!std::isfinite(response_codes) || response_codes < 0.0 || response_codes > 255.0) {
    std::ostringstream s;
    s << "QuantizeResponse: expected a response in [0, 255] ADC codes, got " << response_codes;
    throw std::invalid_argument(s.str());
  }
  return static_cast<std::uint16_t>(std::floor(response_codes * IntensityLut::kUnitsPerCode + 0.5));
}

IntensityLut::IntensityLut(std::vector<std::uint16_t> table, std::uint32_t sample_count,
                           std::string provenance, LutCapture capture)
    : IntensityLut(
          [&table] {
            auto owned = std::make_shared<const std::vector<std::uint16_t>>(std::move(table));
            return Stored{owned, std::span<const std::uint16_t>(*owned)};
          }(),
          sample_count, std::move(provenance), std::move(capture)) {}

IntensityLut::IntensityLut(Stored stored, std::uint32_t sample_count, std::string provenance,
                           LutCapture capture)
    : storage_(std::move(stored.owner)),
      table_(stored.table),
      sample_count_(sample_count),
      provenance_(std::move(provenance)),
      capture_(std::move(capture)) {
  if (table_.size() != kEntryCount) {
    throw std::invalid_argument("IntensityLut: expected " + std::to_string(kEntryCount) +
                                " entries, got " + std::to_string(table_.size()));
  }
  if (provenance_.size() > kMaxProvenanceBytes) {
    throw std::invalid_argument("IntensityLut: provenance must be at most " +
                                std::to_string(kMaxProvenanceBytes) + " bytes, got " +
                                std::to_string(provenance_.size()));
  }
  if (capture_.captured_unix_s < 0) {
    throw std::invalid_argument("IntensityLut: capture time must be >= 0 (1970-01-01), got " +
                                std::to_string(capture_.captured_unix_s));
  }
  if (capture_.sensor_mode.size() > kMaxSensorModeBytes) {
    throw std::invalid_argument("IntensityLut: sensor mode must be at most " +
                                std::to_string(kMaxSensorModeBytes) + " bytes, got " +
                                std::to_string(capture_.sensor_mode.size()));
  }
  // A max reduction the compiler vectorises (16 Mi entries at every load);
  // the first offending entry is looked for only when there is one.
  // (a saturating subtraction: SSE2, the default x86-64 target, has no
  // unsigned 16-bit max).
  std::uint16_t over = 0;
  for (const std::uint16_t v : table_) {
    over |= static_cast<std::uint16_t>(v > kMaxRaw ? v - kMaxRaw : 0);
  }
  if (over != 0) {
    const auto bad =
        std::find_if(table_.begin(), table_.end(), [](std::uint16_t v) { return v > kMaxRaw; });
    throw std::invalid_argument("IntensityLut: entry " + std::to_string(bad - table_.begin()) +
                                " is " + std::to_string(*bad) + ", expected at most " +
                                std::to_string(kMaxRaw) + " (255 ADC codes)");
  }
}

std::vector<std::uint8_t> IntensityLut::Serialize() const {
  const std::string& mode = capture_.sensor_mode;
  const std::size_t text_end = kFixedHeaderBytes + mode.size() + provenance_.size();
  const std::size_t padding = PaddingBytes(kFormatVersion, text_end);
  std::vector<std::uint8_t> out(text_end + padding + kTableBytes + kChecksumBytes);
  std::uint8_t* p = out.data();
  std::memcpy(p, kMagic.data(), kMagic.size());
  p += kMagic.size();
  p = PutU32(p, kFormatVersion);
  p = PutU32(p, kElementTypeU16Code256);
  for (int i = 0; i < 3; ++i) p = PutU32(p, kLevels);
  p = PutU32(p, sample_count_);
  p = PutU64(p, static_cast<std::uint64_t>(capture_.captured_unix_s));
  p = PutU32(p, static_cast<std::uint32_t>(mode.size()));
  p = PutU32(p, static_cast<std::uint32_t>(provenance_.size()));
  std::memcpy(p, mode.data(), mode.size());
  p += mode.size();
  std::memcpy(p, provenance_.data(), provenance_.size());
  p += provenance_.size() + padding;  // the vector is zero-filled
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(p, table_.data(), kTableBytes);
  } else {
    for (std::size_t i = 0; i < table_.size(); ++i) {
      p[2 * i] = static_cast<std::uint8_t>(table_[i]);
      p[2 * i + 1] = static_cast<std::uint8_t>(table_[i] >> 8);
    }
  }
  p += kTableBytes;
  const std::size_t checked = static_cast<std::size_t>(p - out.data());
  PutU64(p, ChecksumOf(kFormatVersion, std::span<const std::uint8_t>(out.data(), checked)));
  return out;
}

IntensityLut IntensityLut::Deserialize(std::span<const std::uint8_t> bytes,
                                       const std::string& source_name) {
  return FromImage(bytes, source_name, nullptr);
}

IntensityLut IntensityLut::FromImage(std::span<const std::uint8_t> bytes,
                                     const std::string& source_name,
                                     std::shared_ptr<const void> mapping) {
  if (bytes.size() < kFixedHeaderBytesV1 + 12) {  // up to the v2 lengths
    Fail(source_name, "truncated: expected at least " +
                          std::to_string(kFixedHeaderBytes + kTableBytes + kChecksumBytes) +
                          " bytes, found " + std::to_string(bytes.size()));
  }
  const std::span<const std::uint8_t> magic = bytes.first(kMagic.size());
  if (!std::equal(magic.begin(), magic.end(), kMagic.begin())) {
    Fail(source_name, "bad magic: expected " + Hex(kMagic) + " (\"BEELUT\\r\\n\"), found " +
                          Hex(magic) + "; not a beeloop LUT file");
  }
  const std::uint8_t* p = bytes.data();
  const std::uint32_t version = GetU32(p + 8);
  if (version < 1 || version > kFormatVersion) {
    Fail(source_name, "unsupported format version: expected 1 to " +
                          std::to_string(kFormatVersion) + ", found " + std::to_string(version));
  }
  const std::uint32_t element_type = GetU32(p + 12);
  if (element_type != kElementTypeU16Code256) {
    Fail(source_name, "unsupported element type: expected " +
                          std::to_string(kElementTypeU16Code256) +
                          " (uint16, 1/256 ADC code), found " + std::to_string(element_type));
  }
  for (int i = 0; i < 3; ++i) {
    const std::uint32_t dim = GetU32(p + 16 + 4 * i);
    if (dim != kLevels) {
      Fail(source_name, "bad dimension " + std::to_string(i) + ": expected " +
                            std::to_string(kLevels) + ", found " + std::to_string(dim));
    }
  }
  const std::uint32_t sample_count = GetU32(p + 28);
  LutCapture capture;
  std::uint32_t mode_bytes = 0;
  std::size_t header_bytes = kFixedHeaderBytesV1;
  std::uint32_t provenance_bytes = GetU32(p + 32);
  if (version >= 2) {
    header_bytes = kFixedHeaderBytes;
    const std::uint64_t captured = GetU64(p + 32);
    if (captured > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      Fail(source_name, "capture time: expected seconds since 1970 (>= 0), found " +
                            std::to_string(static_cast<std::int64_t>(captured)));
    }
    capture.captured_unix_s = static_cast<std::int64_t>(captured);
    mode_bytes = GetU32(p + 40);
    provenance_bytes = GetU32(p + 44);
    if (mode_bytes > kMaxSensorModeBytes) {
      Fail(source_name, "sensor mode length: expected at most " +
                            std::to_string(kMaxSensorModeBytes) + " bytes, found " +
                            std::to_string(mode_bytes));
    }
  }
  if (provenance_bytes > kMaxProvenanceBytes) {
    Fail(source_name, "provenance length: expected at most " + std::to_string(kMaxProvenanceBytes) +
                          " bytes, found " + std::to_string(provenance_bytes));
  }
  const std::size_t text_end = header_bytes + mode_bytes + provenance_bytes;
  const std::size_t padding = PaddingBytes(version, text_end);
  const std::size_t expected = text_end + padding + kTableBytes + kChecksumBytes;
  if (bytes.size() != expected) {
    Fail(source_name, std::string(bytes.size() < expected ? "truncated" : "trailing bytes") +
                          ": expected " + std::to_string(expected) + " bytes, found " +
                          std::to_string(bytes.size()));
  }
  if (std::any_of(p + text_end, p + text_end + padding, [](std::uint8_t b) { return b != 0; })) {
    Fail(source_name, "expected " + std::to_string(padding) + " zero bytes of padding at offset " +
                          std::to_string(text_end) + ", found other bytes");
  }
  const std::size_t checked = expected - kChecksumBytes;
  const std::uint64_t stored = GetU64(p + checked);
  const std::uint64_t computed = ChecksumOf(version, bytes.first(checked));
  if (stored != computed) {
    Fail(source_name, std::string("checksum mismatch (") + ChecksumName(version) +
                          " over header and table): expected " + Hex64(stored) +
                          " as stored in the file, found " + Hex64(computed) +
                          "; the file is corrupt");
  }
  capture.sensor_mode.assign(reinterpret_cast<const char*>(p + header_bytes), mode_bytes);
  std::string provenance(reinterpret_cast<const char*>(p + header_bytes + mode_bytes),
                         provenance_bytes);
  const std::uint8_t* table_bytes = p + text_end + padding;
  const auto stored_table = [&]() -> Stored {
    if (mapping != nullptr && std::endian::native == std::endian::little &&
        reinterpret_cast<std::uintptr_t>(table_bytes) % alignof(std::uint16_t) == 0) {
      // In place: the bytes are little-endian uint16 at an aligned address,
      // and the mapping lives as long as the table.
      return {std::move(mapping),
              std::span(reinterpret_cast<const std::uint16_t*>(table_bytes), kEntryCount)};
    }
    auto copy = std::make_shared<std::vector<std::uint16_t>>(kEntryCount);
    std::vector<std::uint16_t>& table = *copy;
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(table.data(), table_bytes, kTableBytes);
    } else {
      for (std::size_t i = 0; i < kEntryCount; ++i) {
        table[i] = static_cast<std::uint16_t>(table_bytes[2 * i] | (table_bytes[2 * i + 1] << 8));
      }
    }
    return {copy, std::span<const std::uint16_t>(table)};
  };
  try {
    return IntensityLut(stored_table(), sample_count, std::move(provenance), std::move(capture));
  } catch (const std::invalid_argument& e) {
    Fail(source_name, e.what());
  }
}

void IntensityLut::Save(const std::filesystem::path& path) const {
  const std::vector<std::uint8_t> bytes = Serialize();
  // A name of its own (host and pid: two builds, or two nodes on one shared
  // folder, never write one file), removed on any failure: no 32 MiB leftovers.
  char host[256] = "host";
  (void)::gethostname(host, sizeof host - 1);
  const std::filesystem::path tmp =
      path.string() + ".tmp." + host + "." + std::to_string(::getpid());
  int fd = -1;
  const auto io_error = [&](const std::string& what) {
    const int err = errno;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error("IntensityLut::Save: '" + tmp.string() + "': " + what + ": " +
                             std::strerror(err));
  };
  fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) io_error("cannot create");
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      io_error("write failed");
    }
    written += static_cast<std::size_t>(n);
  }
  // fsync before rename so a crash leaves either the old file or the whole new one.
  if (::fsync(fd) != 0) io_error("fsync failed");
  const int closed = ::close(fd);
  fd = -1;
  if (closed != 0) io_error("close failed");
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    ::unlink(tmp.c_str());
    throw std::runtime_error("IntensityLut::Save: cannot rename '" + tmp.string() + "' to '" +
                             path.string() + "': " + ec.message());
  }
}

IntensityLut IntensityLut::Load(const std::filesystem::path& path) {
  if (const auto why = NotARegularFile(path)) {
    throw std::runtime_error("IntensityLut: '" + path.string() +
                             "': cannot open for reading: " + *why);
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw std::runtime_error("IntensityLut: '" + path.string() +
                             "': cannot open for reading: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw std::runtime_error("IntensityLut: '" + path.string() +
                             "': cannot size: " + std::strerror(err));
  }
  // Refuse before mapping: a directory or a wrong multi-GB file is not a LUT.
  constexpr auto kMaxBytes = static_cast<off_t>(kFixedHeaderBytes + kTableBytes + kChecksumBytes +
                                                kMaxProvenanceBytes + kMaxSensorModeBytes);
  if (S_ISDIR(st.st_mode) || st.st_size > kMaxBytes) {
    ::close(fd);
    throw std::runtime_error(
        "IntensityLut: '" + path.string() + "': expected a LUT file of at most " +
        std::to_string(kMaxBytes) + " bytes, found " +
        (S_ISDIR(st.st_mode) ? std::string("a directory") : std::to_string(st.st_size) + " bytes"));
  }
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size == 0) {
    ::close(fd);
    return Deserialize({}, path.string());  // says what was expected
  }
  // Mapped, not read: the page cache's pages are hashed and, for format 3,
  // used as the table without a copy (at start-up, reading the 32 MiB table,
  // hashing it byte by byte and copying it took 150 ms, against a few ms).
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
  const int map_errno = errno;
  ::close(fd);
  if (map == MAP_FAILED) {
    throw std::runtime_error("IntensityLut: '" + path.string() +
                             "': cannot map: " + std::strerror(map_errno));
  }
  // The table may be used in place (format 3), so the mapping is shared with it.
  // Save replaces a file by rename, so a mapped table never changes under a
  // reader; a file truncated in place by another program while mapped would
  // fault on access, as any mapped file does.
  std::shared_ptr<const void> mapping(
      map, [size](const void* m) { ::munmap(const_cast<void*>(m), size); });
  return FromImage(std::span(static_cast<const std::uint8_t*>(map), size), path.string(),
                   std::move(mapping));
}

std::vector<std::uint32_t> NearestSampleLabels(std::span<const CalibrationSample> samples) {
  if (samples.empty()) {
    throw std::invalid_argument("NearestSampleLabels: expected at least one sample, got none");
  }
  std::vector<std::uint32_t> labels(IntensityLut::kEntryCount, kNoLabel);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CalibrationSample& s = samples[i];
    std::uint32_t& slot = labels[IntensityLut::Index(s.r, s.g, s.b)];
    if (slot != kNoLabel) {
      throw std::invalid_argument("NearestSampleLabels: duplicate colour " + ColourText(s) +
                                  " in samples #" + std::to_string(slot) + " and #" +
                                  std::to_string(i) + "; average repeated measurements first");
    }
    slot = static_cast<std::uint32_t>(i);
  }
  LineTransform line(samples);
  std::array<std::uint32_t, 256> buf{};
  // Pass 1: along b (contiguous).
  for (int r = 0; r < 256; ++r) {
    for (int g = 0; g < 256; ++g) {
      line.Run(labels.data() + IntensityLut::Index(r, g, 0), 2, r, g);
    }
  }
  // Pass 2: along g (stride 256). b innermost so consecutive lines share cache lines.
  for (int r = 0; r < 256; ++r) {
    for (int b = 0; b < 256; ++b) {
      const std::size_t base = IntensityLut::Index(r, 0, b);
      for (int g = 0; g < 256; ++g) buf[g] = labels[base + (std::size_t{256} * g)];
      line.Run(buf.data(), 1, r, b);
      for (int g = 0; g < 256; ++g) labels[base + (std::size_t{256} * g)] = buf[g];
    }
  }
  // Pass 3: along r (stride 65536).
  for (int g = 0; g < 256; ++g) {
    for (int b = 0; b < 256; ++b) {
      const std::size_t base = IntensityLut::Index(0, g, b);
      for (int r = 0; r < 256; ++r) buf[r] = labels[base + (std::size_t{65536} * r)];
      line.Run(buf.data(), 0, g, b);
      for (int r = 0; r < 256; ++r) labels[base + (std::size_t{65536} * r)] = buf[r];
    }
  }
  return labels;
}

IntensityLut BuildLutFromSamples(std::span<const CalibrationSample> samples, std::string provenance,
                                 LutCapture capture) {
  if (samples.size() > IntensityLut::kEntryCount) {
    throw std::invalid_argument("BuildLutFromSamples: expected at most 2^24 samples, got " +
                                std::to_string(samples.size()));
  }
  std::vector<std::uint16_t> quantised(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double v = samples[i].response_codes;
    if (!std::isfinite(v) || v < 0.0 || v > 255.0) {
      std::ostringstream s;
      s << "BuildLutFromSamples: sample #" << i << " colour " << ColourText(samples[i])
        << ": expected a response in [0, 255] ADC codes, got " << v;
      throw std::invalid_argument(s.str());
    }
    quantised[i] = QuantizeResponse(v);
  }
  std::vector<std::uint32_t> labels = NearestSampleLabels(samples);
  std::vector<std::uint16_t> table(IntensityLut::kEntryCount);
  for (std::size_t i = 0; i < table.size(); ++i) table[i] = quantised[labels[i]];
  return IntensityLut(std::move(table), static_cast<std::uint32_t>(samples.size()),
                      std::move(provenance), std::move(capture));
}

std::string FormatUtc(std::int64_t unix_s) {
  const auto t = static_cast<std::time_t>(unix_s);
  std::tm utc{};
  char text[32] = {};
  if (gmtime_r(&t, &utc) == nullptr ||
      std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc) == 0) {
    throw std::invalid_argument("FormatUtc: cannot format " + std::to_string(unix_s));
  }
  return text;
}

std::int64_t ParseUtc(const std::string& text) {
  const auto bad = [&] {
    throw std::invalid_argument("expected a UTC time 'YYYY-MM-DDTHH:MM:SSZ' (1970..9999), found '" +
                                text + "'");
  };
  // Positions of the digits and separators of "YYYY-MM-DDTHH:MM:SSZ".
  constexpr std::string_view kShape = "dddd-dd-ddTdd:dd:ddZ";
  if (text.size() != kShape.size()) bad();
  for (std::size_t i = 0; i < kShape.size(); ++i) {
    const bool digit = text[i] >= '0' && text[i] <= '9';
    if (kShape[i] == 'd' ? !digit : text[i] != kShape[i]) bad();
  }
  const auto number = [&](std::size_t at, std::size_t n) {
    std::int64_t v = 0;
    for (std::size_t i = at; i < at + n; ++i) v = 10 * v + (text[i] - '0');
    return v;
  };
  const std::int64_t year = number(0, 4), month = number(5, 2), day = number(8, 2);
  const std::int64_t hour = number(11, 2), minute = number(14, 2), second = number(17, 2);
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (year < 1970 || month < 1 || month > 12 || day < 1 ||
      day > kDays[month - 1] + (month == 2 && leap ? 1 : 0) || hour > 23 || minute > 59 ||
      second > 59) {
    bad();
  }
  std::tm utc{};
  utc.tm_year = static_cast<int>(year - 1900);
  utc.tm_mon = static_cast<int>(month - 1);
  utc.tm_mday = static_cast<int>(day);
  utc.tm_hour = static_cast<int>(hour);
  utc.tm_min = static_cast<int>(minute);
  utc.tm_sec = static_cast<int>(second);
  return static_cast<std::int64_t>(timegm(&utc));
}

}  // namespace beeloop::sensors
