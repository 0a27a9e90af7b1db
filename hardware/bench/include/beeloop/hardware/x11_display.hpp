#pragma once
/// The stimulus display on a real X server (paper Section II-B-1: the chip,
/// through its lens, looks at an LCD that shows the rendered world), and the
/// emulated chip's view of it.
///
/// X11Display puts each rendered frame into a borderless window covering one
/// monitor (an XRandR output), scaled by nearest neighbour into the rectangle
/// that the bench aligns with the sensor's active area; the rest is black.
/// X11ScreenSource reads a region of the screen back, as a camera looking at
/// the monitor would, so the emulated chip can look at a real X server
/// (Xvfb in tests) instead of the offscreen display.
///
/// Timestamps: with the Present extension (X.Org servers, Xvfb included)
/// each frame is drawn into a pixmap and presented, at the next vertical
/// blank with vsync (no tearing) or at once without; PresentationTime_s() is
/// the server's PresentComplete time (UST, CLOCK_MONOTONIC microseconds) and
/// Show() returns after it. On a panel the light follows after the LCD's
/// response (about 10 ms), and on a composited desktop after the
/// compositor's frame. Without Present the frame is drawn straight into the
/// window and timed when XSync returns (not a vblank). Measure a bench's real
/// latency with the sensor as the photodiode (`beeloop calibrate latency`).
///
/// Errors: HardwareError kNoDevice when the X display cannot be opened or the
/// output does not exist; kIo when the server refuses a request; kTimeout when
/// a window manager never maps the window; a rectangle that does not fit is
/// std::invalid_argument.

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/core/image.hpp"
#include "beeloop/hardware/stimulus_display.hpp"

namespace beeloop::hardware {

/// A rectangle in pixels: x, y of the top-left corner, width, height.
using PixelRect = std::array<int, 4>;

struct X11DisplayConfig {
  /// X display name (":0", "host:1.0"); "" = the DISPLAY environment variable.
  std::string display_name;
  /// XRandR output ("HDMI-1", "DP-2"); "" = the first connected output with a
  /// mode set, or the whole screen when the server has no RandR outputs.
  std::string output;
  /// true: a borderless override-redirect window covering the output, over
  /// everything (no window manager involved). false: an ordinary window of the
  /// output's size that the window manager may decorate and move (debugging on
  /// a desktop; ScreenRect() follows it).
  bool fullscreen = true;
  /// Where the frame lands inside the output: x, y, width, height in pixels,
  /// the output's top-left corner being (0, 0). All -1: the largest centred
  /// square (a 1920 x 1080 output: {420, 0, 1080, 1080}).
  PixelRect rect_px{-1, -1, -1, -1};
  std::string title = "beeloop stimulus";
  /// Share the image with the server through MIT-SHM when it can (a local
  /// server); false: always send it over the socket with XPutImage.
  bool use_shm = true;
  /// With the Present extension (any X.Org server, Xvfb included): true
  /// shows each frame at the next vertical blank (no tearing) and Show()
  /// returns once it is on screen; false presents at once (it may tear).
  /// Either way the presentation time is the server's own (PresentComplete's
  /// UST, CLOCK_MONOTONIC). A server without Present falls back to drawing
  /// directly, timed when XSync returns (Describe() says which).
  bool vsync = true;
};

/// One XRandR output as the server reports it.
struct X11Output {
  std::string name;
  bool connected = false;
  /// Root-window coordinates of its CRTC; all 0 when it has no mode set.
  PixelRect rect_px{0, 0, 0, 0};
};

/// The outputs of the X display (display_name "" = $DISPLAY); empty when the
/// server has no RandR. Throws HardwareError kNoDevice if it cannot be opened.
[[nodiscard]] std::vector<X11Output> ListX11Outputs(const std::string& display_name);

/// The destination-to-source index of the nearest-neighbour scaling, the same
/// integer mapping the chip emulator's optics use: dst * src_size / dst_size.
[[nodiscard]] constexpr int NearestSourceIndex(int dst, int dst_size, int src_size) {
  return static_cast<int>(static_cast<long long>(dst) * src_size / dst_size);
}

class X11Display final : public StimulusDisplay {
 public:
  /// Opens the display, finds the output, maps the window (black) and waits
  /// until the server has mapped it. Throws HardwareError kNoDevice (display
  /// or output missing, no 24-bit TrueColor visual), std::invalid_argument
  /// (rect_px does not fit the output).
  explicit X11Display(X11DisplayConfig config);
  ~X11Display() override;

  /// Scales an RGB frame of any size into the rectangle, presents it (at the
  /// next vblank with vsync) and returns once the server says it is out;
  /// without Present, draws it into the window and waits for XSync. Throws
  /// std::invalid_argument for a frame that is empty or not RGB, HardwareError
  /// kIo if the server refused the drawing or the presentation, kTimeout if no
  /// presentation completed within 1 s.
  void Show(const Image& rgb) override;
  /// The Present extension's frame counter (MSC) at the last presentation;
  /// 0 without Present.
  [[nodiscard]] std::uint64_t PresentedMsc() const;
  /// CLOCK_MONOTONIC seconds of the last presentation (NaN before any): the
  /// server's PresentComplete time on a local server, else when this process
  /// learnt of it (or when XSync returned, without Present). See the header
  /// comment.
  [[nodiscard]] double PresentationTime_s() const override;
  [[nodiscard]] std::string Describe() const override;

  /// Where the frame lands, in root-window coordinates (asks the server, so a
  /// window-managed window that was moved is followed).
  [[nodiscard]] PixelRect ScreenRect() const;
  /// The display's name as opened (":97"), for a second connection to it.
  [[nodiscard]] std::string DisplayName() const;
  /// The output the window covers ("screen" on Xvfb; "" when no RandR).
  [[nodiscard]] std::string OutputName() const;
  /// True when frames go through MIT-SHM, false when through XPutImage.
  [[nodiscard]] bool UsesShm() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct X11ScreenSourceConfig {
  /// "" = the DISPLAY environment variable.
  std::string display_name;
  /// Root-window region to read: x, y, width, height. All -1: the whole root window.
  PixelRect rect_px{-1, -1, -1, -1};
  /// Read through MIT-SHM when the server allows it (a local server); false:
  /// always over the socket (XGetSubImage).
  bool use_shm = true;
};

/// What the emulated chip's lens sees on an X server: each Latest() reads the
/// region from the root window with XGetImage on a connection of its own, so
/// it sees whatever is on screen (the X11Display's frame, or any other
/// window), as a camera looking at the monitor would. Thread-safe.
class X11ScreenSource final : public IrradianceSource {
 public:
  /// Throws HardwareError kNoDevice (display missing, no TrueColor root
  /// visual), std::invalid_argument (the region does not fit the root window).
  explicit X11ScreenSource(X11ScreenSourceConfig config);
  /// Looks at where `display` puts its frame (its display, its ScreenRect() now).
  explicit X11ScreenSource(const X11Display& display);
  ~X11ScreenSource() override;

  /// Grabs the region; a grab that differs from the previous one starts a new
  /// generation. Copies it into `out` (RGB, the region's size) and returns true
  /// when its generation is not `*generation`; otherwise leaves `out` alone and
  /// returns false. Throws HardwareError kIo if the server refuses the read.
  bool Latest(Image* out, std::uint64_t* generation) const override;

  [[nodiscard]] PixelRect rect_px() const;
  /// True when grabs go through MIT-SHM, false when over the socket.
  [[nodiscard]] bool UsesShm() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace beeloop::hardware
