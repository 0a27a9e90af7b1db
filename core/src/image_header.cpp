#include "beeloop/core/image_header.hpp"

#include <array>
#include <cctype>
#include <fstream>
#include <optional>
#include <string_view>

#include "beeloop/core/regular_file.hpp"

namespace beeloop {
namespace {

/// Reads the header bytes, counting them so that no format makes the search
/// run through a large file.
class HeaderReader {
 public:
  explicit HeaderReader(std::istream& in) : in_(in) {}

  /// The next `n` bytes; throws when the file ends first.
  void Read(void* out, std::size_t n) {
    Budget(n);
    in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(in_.gcount()) != n) Fail("the file ends inside the header");
    pos_ += n;
  }
  std::uint8_t U8() {
    std::uint8_t b = 0;
    Read(&b, 1);
    return b;
  }
  /// Whether another byte follows (without consuming it).
  bool AtEnd() { return in_.peek() == std::char_traits<char>::eof(); }
  std::uint64_t Unsigned(std::size_t bytes, bool big_endian) {
    std::array<std::uint8_t, 8> b{};
    Read(b.data(), bytes);
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < bytes; ++i) {
      v |= std::uint64_t{b[big_endian ? bytes - 1 - i : i]} << (8 * i);
    }
    return v;
  }
  std::uint64_t BE(std::size_t bytes) { return Unsigned(bytes, true); }
  std::uint64_t LE(std::size_t bytes) { return Unsigned(bytes, false); }
  void Skip(std::uint64_t n) {
    Budget(n);
    in_.ignore(static_cast<std::streamsize>(n));
    if (static_cast<std::uint64_t>(in_.gcount()) != n) Fail("the file ends inside the header");
    pos_ += n;
  }
  /// Moves to absolute offset `to` (TIFF directories may lie anywhere).
  void SeekTo(std::uint64_t to) {
    if (to >= kMaxImageHeaderSearchBytes) {
      Fail("the size is stored at byte " + std::to_string(to) + ", past the first " +
           std::to_string(kMaxImageHeaderSearchBytes) + " bytes searched");
    }
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(to));
    if (!in_) Fail("the header points past the end of the file");
    pos_ = to;
  }
  [[noreturn]] static void Fail(const std::string& why) { throw ImageError(why); }

 private:
  void Budget(std::uint64_t n) {
    if (n > kMaxImageHeaderSearchBytes || pos_ + n > kMaxImageHeaderSearchBytes) {
      Fail("no image size in the first " + std::to_string(kMaxImageHeaderSearchBytes) + " bytes");
    }
  }
  std::istream& in_;
  std::uint64_t pos_ = 0;
};

ImageHeader Sized(std::string format, std::uint64_t width, std::uint64_t height) {
  if (width == 0 || height == 0) {
    HeaderReader::Fail(format + " header declares a size of " + std::to_string(width) + "x" +
                       std::to_string(height) + ": expected a width and height of at least 1");
  }
  return {std::move(format), width, height};
}

ImageHeader Png(HeaderReader& r) {
  r.Skip(8 - 4);  // rest of the signature (the first four bytes matched)
  const std::uint64_t length = r.BE(4);
  std::array<char, 4> type{};
  r.Read(type.data(), 4);
  if (std::string_view(type.data(), 4) != "IHDR" || length != 13) {
    HeaderReader::Fail("PNG: expected the IHDR chunk (13 bytes) first");
  }
  const std::uint64_t w = r.BE(4), h = r.BE(4);
  if (w > 0x7fffffffu || h > 0x7fffffffu) {
    HeaderReader::Fail("PNG: IHDR declares " + std::to_string(w) + "x" + std::to_string(h) +
                       ": expected sides below 2^31");
  }
  return Sized("PNG", w, h);
}

ImageHeader Jpeg(HeaderReader& r) {
  // Segments follow SOI until a frame header (SOFn) gives the size; APPn
  // segments (EXIF, ICC profiles) may come first and are skipped by length.
  for (;;) {
    std::uint8_t b = r.U8();
    if (b != 0xFF) HeaderReader::Fail("JPEG: expected a marker (0xFF), found a data byte");
    while (b == 0xFF) b = r.U8();  // fill bytes
    const std::uint8_t marker = b;
    if ((marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) continue;  // no length
    if (marker == 0xD9 || marker == 0xDA) {
      HeaderReader::Fail("JPEG: expected a frame header (SOF) before the image data");
    }
    const std::uint64_t length = r.BE(2);
    if (length < 2) HeaderReader::Fail("JPEG: segment length below 2");
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (!sof) {
      r.Skip(length - 2);
      continue;
    }
    if (length < 8) HeaderReader::Fail("JPEG: frame header shorter than 8 bytes");
    (void)r.U8();  // sample precision
    const std::uint64_t h = r.BE(2), w = r.BE(2);
    if (h == 0) {
      // The height would come later in a DNL segment, which decoders rarely support.
      HeaderReader::Fail("JPEG: frame header declares height 0 (DNL): expected the height");
    }
    return Sized("JPEG", w, h);
  }
}

ImageHeader Bmp(HeaderReader& r) {
  r.Skip(14 - 4);  // rest of the file header
  const std::uint64_t dib = r.LE(4);
  if (dib == 12) {  // OS/2 BITMAPCOREHEADER: 16-bit unsigned sides
    const std::uint64_t w = r.LE(2), h = r.LE(2);
    return Sized("BMP", w, h);
  }
  if (dib < 16) HeaderReader::Fail("BMP: unknown DIB header of " + std::to_string(dib) + " bytes");
  const auto w = static_cast<std::int32_t>(static_cast<std::uint32_t>(r.LE(4)));
  const auto h = static_cast<std::int32_t>(static_cast<std::uint32_t>(r.LE(4)));
  if (w < 0) HeaderReader::Fail("BMP: negative width " + std::to_string(w));
  // A negative height means rows stored top-down.
  const std::int64_t ah = h < 0 ? -std::int64_t{h} : std::int64_t{h};
  return Sized("BMP", static_cast<std::uint64_t>(w), static_cast<std::uint64_t>(ah));
}

/// Netpbm's header tokens: whitespace-separated, `#` starts a comment to the end of the line.
std::string PnmToken(HeaderReader& r) {
  std::string token;
  for (;;) {
    if (r.AtEnd()) {
      if (!token.empty()) return token;
      HeaderReader::Fail("PNM: the file ends inside the header");
    }
    const char c = static_cast<char>(r.U8());
    if (c == '#' && token.empty()) {
      while (!r.AtEnd() && r.U8() != '\n') {
      }
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(c)) != 0) {
      if (token.empty()) continue;
      return token;
    }
    token += c;
    if (token.size() > 32) HeaderReader::Fail("PNM: header token longer than 32 characters");
  }
}

std::uint64_t PnmNumber(const std::string& token, const std::string& what) {
  if (token.empty() || token.size() > 18 ||
      token.find_first_not_of("0123456789") != std::string::npos) {
    HeaderReader::Fail("PNM: expected the " + what + " as a decimal number, found '" + token + "'");
  }
  return std::stoull(token);
}

ImageHeader Pnm(HeaderReader& r, char kind) {
  if (kind == '7') {  // PAM: "WIDTH n" / "HEIGHT n" lines until ENDHDR
    std::optional<std::uint64_t> w, h;
    for (;;) {
      const std::string key = PnmToken(r);
      if (key == "ENDHDR") break;
      if (key == "WIDTH") w = PnmNumber(PnmToken(r), "width");
      if (key == "HEIGHT") h = PnmNumber(PnmToken(r), "height");
    }
    if (!w || !h) HeaderReader::Fail("PAM: expected WIDTH and HEIGHT before ENDHDR");
    return Sized("PAM", *w, *h);
  }
  const std::uint64_t w = PnmNumber(PnmToken(r), "width");
  const std::uint64_t h = PnmNumber(PnmToken(r), "height");
  return Sized(kind == 'F' || kind == 'f' ? "PFM" : "PNM", w, h);
}

ImageHeader Tiff(HeaderReader& r, bool big_endian) {
  const std::uint64_t version = r.Unsigned(2, big_endian);
  const bool big_tiff = version == 43;
  if (version != 42 && !big_tiff) HeaderReader::Fail("TIFF: unknown version");
  const std::size_t offset_bytes = big_tiff ? 8 : 4;
  if (big_tiff) {
    if (r.Unsigned(2, big_endian) != 8 || r.Unsigned(2, big_endian) != 0) {
      HeaderReader::Fail("BigTIFF: expected 8-byte offsets");
    }
  }
  r.SeekTo(r.Unsigned(offset_bytes, big_endian));  // first image file directory
  const std::uint64_t entries = r.Unsigned(big_tiff ? 8 : 2, big_endian);
  std::optional<std::uint64_t> w, h;
  for (std::uint64_t i = 0; i < entries && !(w && h); ++i) {
    const std::uint64_t tag = r.Unsigned(2, big_endian);
    const std::uint64_t type = r.Unsigned(2, big_endian);
    (void)r.Unsigned(offset_bytes, big_endian);  // value count
    // The value sits left-justified in the value field: read its own width.
    std::uint64_t value = 0;
    std::size_t used = 0;
    if (type == 3) {  // SHORT
      value = r.Unsigned(2, big_endian);
      used = 2;
    } else if (type == 4) {  // LONG
      value = r.Unsigned(4, big_endian);
      used = 4;
    } else if (type == 16 && big_tiff) {  // LONG8
      value = r.Unsigned(8, big_endian);
      used = 8;
    }
    r.Skip(offset_bytes - used);
    if (used == 0) continue;
    if (tag == 256) w = value;  // ImageWidth
    if (tag == 257) h = value;  // ImageLength
  }
  if (!w || !h) HeaderReader::Fail("TIFF: expected ImageWidth and ImageLength in the first IFD");
  return Sized("TIFF", *w, *h);
}

ImageHeader WebP(HeaderReader& r) {
  r.Skip(4);  // RIFF size
  std::array<char, 4> tag{};
  r.Read(tag.data(), 4);
  if (std::string_view(tag.data(), 4) != "WEBP") {
    HeaderReader::Fail("RIFF file that is not WebP: expected an image");
  }
  r.Read(tag.data(), 4);
  const std::string_view chunk(tag.data(), 4);
  (void)r.LE(4);  // chunk size
  if (chunk == "VP8 ") {
    r.Skip(3);  // frame tag
    if (r.U8() != 0x9D || r.U8() != 0x01 || r.U8() != 0x2A) {
      HeaderReader::Fail("WebP: expected the VP8 start code");
    }
    const std::uint64_t w = r.LE(2) & 0x3FFF, h = r.LE(2) & 0x3FFF;
    return Sized("WebP", w, h);
  }
  if (chunk == "VP8L") {
    if (r.U8() != 0x2F) HeaderReader::Fail("WebP: expected the VP8L signature");
    const std::uint64_t bits = r.LE(4);
    return Sized("WebP", (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1);
  }
  if (chunk == "VP8X") {
    r.Skip(4);  // flags, reserved
    const std::uint64_t w = r.LE(3) + 1, h = r.LE(3) + 1;
    return Sized("WebP", w, h);
  }
  HeaderReader::Fail("WebP: expected a VP8, VP8L or VP8X chunk first");
}

std::string HexBytes(const std::array<std::uint8_t, 4>& b, std::size_t n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) s += ' ';
    s += kHex[b[i] >> 4];
    s += kHex[b[i] & 15];
  }
  return s;
}

}  // namespace

ImageHeader ParseImageHeader(std::istream& in) {
  HeaderReader r(in);
  std::array<std::uint8_t, 4> magic{};
  std::size_t got = 0;
  while (got < magic.size() && !r.AtEnd()) magic[got++] = r.U8();
  const auto starts = [&](std::initializer_list<std::uint8_t> sig) {
    std::size_t i = 0;
    for (std::uint8_t s : sig) {
      if (i >= got || magic[i++] != s) return false;
    }
    return true;
  };
  if (starts({0x89, 'P', 'N', 'G'})) return Png(r);
  if (starts({0xFF, 0xD8})) {
    r.SeekTo(2);  // the two bytes after SOI already belong to the first segment
    return Jpeg(r);
  }
  if (starts({'B', 'M'})) return Bmp(r);
  if (got >= 2 && magic[0] == 'P' &&
      ((magic[1] >= '1' && magic[1] <= '7') || magic[1] == 'F' || magic[1] == 'f')) {
    r.SeekTo(2);  // tokens start right after the magic number
    return Pnm(r, static_cast<char>(magic[1]));
  }
  if (starts({'I', 'I', 42}) || starts({'M', 'M', 0}) || starts({'I', 'I', 43})) {
    r.SeekTo(2);
    return Tiff(r, magic[0] == 'M');
  }
  if (starts({'R', 'I', 'F', 'F'})) return WebP(r);
  if (got == 0) HeaderReader::Fail("the file is empty");
  HeaderReader::Fail("expected a PNG, JPEG, BMP, PNM/PAM/PFM, TIFF or WebP image, found " +
                     std::string(got < 4 ? "a file of " + std::to_string(got) + " bytes"
                                         : "first bytes " + HexBytes(magic, got)));
}

ImageHeader CheckImageFile(const std::filesystem::path& file, std::uint64_t max_pixels) {
  const std::string where = "image '" + file.string() + "': ";
  if (const auto why = NotARegularFile(file)) throw ImageError(where + *why);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ImageError(where + "cannot open for reading");
  ImageHeader h;
  try {
    h = ParseImageHeader(in);
  } catch (const ImageError& e) {
    throw ImageError(where + e.what());
  }
  // width and height are below 2^32 in every format read, so the product does not overflow.
  if (h.Pixels() > max_pixels) {
    throw ImageError(where + "expected at most " + std::to_string(max_pixels) + " pixels, the " +
                     h.format + " header declares " + std::to_string(h.width) + "x" +
                     std::to_string(h.height) + " = " + std::to_string(h.Pixels()) +
                     " (refused before decoding)");
  }
  return h;
}

void CheckDecodedSize(const ImageHeader& header, std::int64_t decoded_width,
                      std::int64_t decoded_height, const std::filesystem::path& file) {
  const auto w = static_cast<std::uint64_t>(decoded_width);
  const auto h = static_cast<std::uint64_t>(decoded_height);
  if (decoded_width < 0 || decoded_height < 0 ||
      !((w == header.width && h == header.height) || (w == header.height && h == header.width))) {
    throw ImageError("image '" + file.string() + "': the " + header.format + " header declares " +
                     std::to_string(header.width) + "x" + std::to_string(header.height) +
                     " but it decodes to " + std::to_string(decoded_width) + "x" +
                     std::to_string(decoded_height));
  }
}

}  // namespace beeloop
