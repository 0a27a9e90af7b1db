#include "beeloop/hardware/x11_display.hpp"

// Xlib defines macros (None, Bool, Status, True, False...) that collide with
// ordinary names, so it is included here only, never in the header.
#include <X11/Xatom.h>
#include <X11/Xlib.h>
#include <X11/Xutil.h>
#include <X11/extensions/XShm.h>
#include <X11/extensions/Xpresent.h>
#include <X11/extensions/Xrandr.h>
#include <poll.h>
#include <sys/ipc.h>
#include <sys/shm.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <tuple>
#include <utility>
#include <vector>

#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/serial_port.hpp"

namespace beeloop::hardware {
namespace {

std::string RectText(const PixelRect& r) {
  return std::to_string(r[2]) + "x" + std::to_string(r[3]) + "+" + std::to_string(r[0]) + "+" +
         std::to_string(r[1]);
}

// ---------------------------------------------------------------------------
// X errors. Xlib's default error handler prints the error and exits the
// process; a bench run should get an exception instead. One process-wide
// handler records errors for the connections opened here and passes those of
// any other connection (a GL window, a GUI) on to the handler it replaced.

struct TrappedError {
  int code = 0;
  int request = 0;
  int minor = 0;
};

std::mutex& TrapMutex() {
  static std::mutex mutex;
  return mutex;
}

std::map<Display*, TrappedError>& Trapped() {
  static std::map<Display*, TrappedError> trapped;
  return trapped;
}

XErrorHandler g_previous_handler = nullptr;  // written once, under std::call_once

int OnXError(Display* display, XErrorEvent* event) {
  {
    std::lock_guard<std::mutex> lock(TrapMutex());
    auto it = Trapped().find(display);
    if (it != Trapped().end()) {
      if (it->second.code == 0) {
        it->second = TrappedError{event->error_code, event->request_code, event->minor_code};
      }
      return 0;
    }
  }
  return g_previous_handler != nullptr ? g_previous_handler(display, event) : 0;
}

void InitXlibOnce() {
  static std::once_flag once;
  std::call_once(once, [] {
    // Each class talks to the server on its own connection from its own thread
    // (the display from the main thread, the source from the emulated board's);
    // Xlib's process-wide state still wants the locks.
    XInitThreads();
    g_previous_handler = XSetErrorHandler(OnXError);
  });
}

/// One connection to an X server, registered with the error trap.
class Connection {
 public:
  explicit Connection(const std::string& requested_name) {
    InitXlibOnce();
    const char* env = std::getenv("DISPLAY");
    const std::string name = requested_name.empty()
                                 ? (env != nullptr ? std::string(env) : std::string())
                                 : requested_name;
    if (name.empty()) {
      throw HardwareError(
          HardwareError::Kind::kNoDevice,
          "cannot open an X display: no display name was given and DISPLAY is not set (or "
          "empty). For a bench with no desktop, start an X server (Xvfb for tests: `Xvfb :97 "
          "-screen 0 1280x1024x24 &`, then DISPLAY=:97)");
    }
    display_ = XOpenDisplay(name.c_str());
    if (display_ == nullptr) {
      const char* source = requested_name.empty() ? "from DISPLAY" : "from display_name";
      throw HardwareError(HardwareError::Kind::kNoDevice,
                          "cannot open X display '" + name + "' (" + source +
                              "): is an X server running there, and may this user connect "
                              "(XAUTHORITY, xhost)? For a bench with no desktop, start one "
                              "(Xvfb for tests)");
    }
    std::lock_guard<std::mutex> lock(TrapMutex());
    Trapped()[display_] = TrappedError{};
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection() {
    XCloseDisplay(display_);
    std::lock_guard<std::mutex> lock(TrapMutex());
    Trapped().erase(display_);
  }

  [[nodiscard]] Display* get() const { return display_; }
  [[nodiscard]] std::string name() const { return DisplayString(display_); }

  /// Waits until the server has handled every request; false (and the error
  /// forgotten) if it refused one of them.
  bool SyncOk() {
    XSync(display_, False);
    return TakeError().code == 0;
  }

  /// Waits until the server has handled every request; throws HardwareError
  /// kIo naming `what` if it refused one of them.
  void Sync(const std::string& what) {
    XSync(display_, False);
    ThrowIfError(what);
  }

  void ThrowIfError(const std::string& what) {
    const TrappedError error = TakeError();
    if (error.code == 0) return;
    char text[256] = {};
    XGetErrorText(display_, error.code, text, sizeof(text));
    throw HardwareError(HardwareError::Kind::kIo, "X display '" + name() + "' refused " + what +
                                                      ": " + text + " (request " +
                                                      std::to_string(error.request) + "." +
                                                      std::to_string(error.minor) + ")");
  }

 private:
  TrappedError TakeError() {
    std::lock_guard<std::mutex> lock(TrapMutex());
    return std::exchange(Trapped()[display_], TrappedError{});
  }

  Display* display_ = nullptr;
};

// ---------------------------------------------------------------------------
// Pixels: 24-bit TrueColor, 8 bits a channel, wherever the server puts them.

struct ChannelLayout {
  int red_shift = 0;
  int green_shift = 0;
  int blue_shift = 0;
};

/// Shifts of 8-bit channel masks; false when a mask is not 8 contiguous bits.
bool LayoutFromMasks(unsigned long red, unsigned long green, unsigned long blue,
                     ChannelLayout* layout) {
  auto shift_of = [](unsigned long mask, int* shift) {
    if (mask == 0 || std::popcount(mask) != 8) return false;
    *shift = std::countr_zero(mask);
    return (mask >> *shift) == 0xFFul;
  };
  return shift_of(red, &layout->red_shift) && shift_of(green, &layout->green_shift) &&
         shift_of(blue, &layout->blue_shift);
}

/// 32 bits a pixel in this host's byte order: pixels can be read and written as uint32.
bool Native32(const XImage* image) {
  constexpr bool kHostIsLsbFirst = std::endian::native == std::endian::little;
  return image->bits_per_pixel == 32 && (image->byte_order == LSBFirst) == kHostIsLsbFirst;
}

/// A ZPixmap image of a fixed size, in shared memory when the server can
/// attach it (a local server), else in this process's memory.
class ZImage {
 public:
  ZImage(Connection* connection, Visual* visual, int depth, int width, int height, bool try_shm)
      : connection_(connection) {
    Display* d = connection->get();
    if (try_shm && XShmQueryExtension(d)) {
      image_ = XShmCreateImage(d, visual, static_cast<unsigned>(depth), ZPixmap, nullptr, &shm_,
                               static_cast<unsigned>(width), static_cast<unsigned>(height));
      if (image_ != nullptr && !AttachShm()) {
        image_->data = nullptr;
        XDestroyImage(image_);
        image_ = nullptr;
      }
    }
    if (image_ == nullptr) {
      image_ = XCreateImage(d, visual, static_cast<unsigned>(depth), ZPixmap, 0, nullptr,
                            static_cast<unsigned>(width), static_cast<unsigned>(height), 32, 0);
      if (image_ == nullptr) {
        throw HardwareError(HardwareError::Kind::kIo,
                            "X display '" + connection->name() + "': cannot create a " +
                                std::to_string(width) + "x" + std::to_string(height) + " image");
      }
      heap_.assign(
          static_cast<std::size_t>(image_->bytes_per_line) * static_cast<std::size_t>(height), 0);
      image_->data = heap_.data();
    }
  }
  ZImage(const ZImage&) = delete;
  ZImage& operator=(const ZImage&) = delete;
  ~ZImage() {
    if (uses_shm_) {
      XShmDetach(connection_->get(), &shm_);
      XSync(connection_->get(), False);
      shmdt(shm_.shmaddr);
    }
    image_->data = nullptr;  // the memory is heap_ or the segment, not Xlib's
    XDestroyImage(image_);
  }

  [[nodiscard]] XImage* get() const { return image_; }
  [[nodiscard]] bool uses_shm() const { return uses_shm_; }

 private:
  bool AttachShm() {
    const std::size_t bytes =
        static_cast<std::size_t>(image_->bytes_per_line) * static_cast<std::size_t>(image_->height);
    shm_.shmid = shmget(IPC_PRIVATE, bytes, IPC_CREAT | 0600);
    if (shm_.shmid < 0) return false;
    void* address = shmat(shm_.shmid, nullptr, 0);
    if (address == reinterpret_cast<void*>(-1)) {
      shmctl(shm_.shmid, IPC_RMID, nullptr);
      return false;
    }
    shm_.shmaddr = static_cast<char*>(address);
    image_->data = shm_.shmaddr;
    shm_.readOnly = False;
    // A remote server answers BadAccess; the trap turns that into false here.
    const bool attached = XShmAttach(connection_->get(), &shm_) != 0 && connection_->SyncOk();
    // Marked for removal now: it disappears when both sides have detached,
    // even if this process dies.
    shmctl(shm_.shmid, IPC_RMID, nullptr);
    if (!attached) {
      shmdt(shm_.shmaddr);
      return false;
    }
    uses_shm_ = true;
    return true;
  }

  Connection* connection_;
  XImage* image_ = nullptr;
  XShmSegmentInfo shm_{};
  bool uses_shm_ = false;
  std::vector<char> heap_;
};

// ---------------------------------------------------------------------------
// RandR outputs.

std::vector<X11Output> QueryOutputs(Display* d) {
  int event_base = 0, error_base = 0, major = 0, minor = 0;
  if (!XRRQueryExtension(d, &event_base, &error_base) || !XRRQueryVersion(d, &major, &minor) ||
      major * 100 + minor < 102) {
    return {};  // outputs and CRTCs came with RandR 1.2
  }
  const Window root = DefaultRootWindow(d);
  XRRScreenResources* resources = major * 100 + minor >= 103 ? XRRGetScreenResourcesCurrent(d, root)
                                                             : XRRGetScreenResources(d, root);
  if (resources == nullptr) return {};
  std::vector<X11Output> outputs;
  for (int i = 0; i < resources->noutput; ++i) {
    XRROutputInfo* info = XRRGetOutputInfo(d, resources, resources->outputs[i]);
    if (info == nullptr) continue;
    X11Output output;
    output.name.assign(info->name, static_cast<std::size_t>(info->nameLen));
    output.connected = info->connection == RR_Connected;
    if (info->crtc != 0) {
      XRRCrtcInfo* crtc = XRRGetCrtcInfo(d, resources, info->crtc);
      if (crtc != nullptr) {
        output.rect_px = {crtc->x, crtc->y, static_cast<int>(crtc->width),
                          static_cast<int>(crtc->height)};
        XRRFreeCrtcInfo(crtc);
      }
    }
    XRRFreeOutputInfo(info);
    outputs.push_back(std::move(output));
  }
  XRRFreeScreenResources(resources);
  return outputs;
}

std::string OutputsText(const std::vector<X11Output>& outputs) {
  std::string text;
  for (const X11Output& o : outputs) {
    if (!text.empty()) text += ", ";
    text += o.name + " (" + (o.connected ? "connected" : "disconnected");
    if (o.rect_px[2] > 0) text += ", " + RectText(o.rect_px);
    text += ")";
  }
  return text;
}

bool HasMode(const X11Output& o) { return o.rect_px[2] > 0 && o.rect_px[3] > 0; }

PixelRect RootRect(Display* d) {
  return {0, 0, DisplayWidth(d, DefaultScreen(d)), DisplayHeight(d, DefaultScreen(d))};
}

/// The output to cover: its name ("" for the whole screen) and its root rectangle.
std::pair<std::string, PixelRect> ChooseOutput(Connection* connection, const std::string& wanted) {
  const std::vector<X11Output> outputs = QueryOutputs(connection->get());
  if (wanted.empty()) {
    for (const X11Output& o : outputs) {
      if (o.connected && HasMode(o)) return {o.name, o.rect_px};
    }
    return {"", RootRect(connection->get())};
  }
  const auto it = std::find_if(outputs.begin(), outputs.end(),
                               [&](const X11Output& o) { return o.name == wanted; });
  if (it == outputs.end()) {
    throw HardwareError(
        HardwareError::Kind::kNoDevice,
        "X display '" + connection->name() + "' has no XRandR output '" + wanted + "'; " +
            (outputs.empty() ? std::string("it reports no outputs (no RandR 1.2): leave output "
                                           "empty for the whole screen")
                             : "its outputs: " + OutputsText(outputs)));
  }
  if (!it->connected || !HasMode(*it)) {
    throw HardwareError(HardwareError::Kind::kNoDevice,
                        "XRandR output '" + wanted + "' on X display '" + connection->name() +
                            "' is " +
                            (it->connected ? "connected but has no mode set" : "disconnected") +
                            " (`xrandr --output " + wanted +
                            " --auto` turns it on); outputs: " + OutputsText(outputs));
  }
  return {it->name, it->rect_px};
}

/// rect_px inside a `width` x `height` area; all -1: the largest centred square.
PixelRect ResolveRect(const PixelRect& rect, int width, int height, const std::string& where) {
  if (rect == PixelRect{-1, -1, -1, -1}) {
    const int side = std::min(width, height);
    return {(width - side) / 2, (height - side) / 2, side, side};
  }
  const auto [x, y, w, h] = rect;
  if (x < 0 || y < 0 || w <= 0 || h <= 0 || x > width - w || y > height - h) {
    throw std::invalid_argument(
        "rect_px {" + std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(w) +
        ", " + std::to_string(h) + "} does not fit " + where + " (" + std::to_string(width) +
        " x " + std::to_string(height) + "): expected x, y >= 0, width, height > 0, x + width <= " +
        std::to_string(width) + ", y + height <= " + std::to_string(height) + ", or all -1");
  }
  return rect;
}

Atom Intern(Display* d, const char* name) { return XInternAtom(d, name, False); }

}  // namespace

std::vector<X11Output> ListX11Outputs(const std::string& display_name) {
  Connection connection(display_name);
  return QueryOutputs(connection.get());
}

// ---------------------------------------------------------------------------

struct X11Display::Impl {
  explicit Impl(X11DisplayConfig c) : config(std::move(c)), connection(config.display_name) {}

  X11DisplayConfig config;
  mutable std::mutex mutex;
  Connection connection;  // Xlib calls on it only under `mutex`
  std::string output_name;
  PixelRect output_rect{};
  PixelRect rect{};  // inside the window, which covers the output
  Visual* visual = nullptr;
  int depth = 24;
  ChannelLayout layout;
  Colormap colormap = 0;
  Window window = 0;
  Cursor blank_cursor = 0;
  GC gc = nullptr;
  std::unique_ptr<ZImage> image;
  std::vector<int> source_offsets;  // per rect column: byte offset of its source pixel in a row
  int source_width = -1;
  double presented_s = std::numeric_limits<double>::quiet_NaN();
  // The Present extension, when the server has it: frames go to one of two
  // pixmaps and are presented from there (the other may still be scanned out).
  int present_opcode = -1;
  Pixmap pixmaps[2] = {0, 0};
  int next_pixmap = 0;
  std::uint32_t present_serial = 0;
  XID present_events = 0;
  std::uint64_t last_msc = 0;

  void Open();
  /// Presents pixmaps[p] and waits for its PresentComplete; returns its UST in seconds.
  double PresentAndWait(Pixmap pixmap);
  void Fill(const Image& rgb);
  void Close();
};

void X11Display::Impl::Open() {
  Display* d = connection.get();
  const int screen = DefaultScreen(d);
  const Window root = RootWindow(d, screen);
  std::tie(output_name, output_rect) = ChooseOutput(&connection, config.output);
  rect = ResolveRect(config.rect_px, output_rect[2], output_rect[3],
                     output_name.empty() ? "the screen" : "output '" + output_name + "'");

  XVisualInfo info{};
  if (DefaultDepth(d, screen) == 24 && DefaultVisual(d, screen)->c_class == TrueColor) {
    visual = DefaultVisual(d, screen);
  } else if (XMatchVisualInfo(d, screen, 24, TrueColor, &info) != 0) {
    visual = info.visual;
  } else {
    throw HardwareError(HardwareError::Kind::kNoDevice,
                        "X display '" + connection.name() +
                            "' has no 24-bit TrueColor visual (start the server with depth 24, "
                            "e.g. Xvfb -screen 0 1280x1024x24)");
  }
  if (!LayoutFromMasks(visual->red_mask, visual->green_mask, visual->blue_mask, &layout)) {
    throw HardwareError(
        HardwareError::Kind::kNoDevice,
        "X display '" + connection.name() + "': the 24-bit visual does not have 8 bits a channel");
  }

  colormap = XCreateColormap(d, root, visual, AllocNone);
  XSetWindowAttributes attributes{};
  attributes.background_pixel = 0;  // black in any TrueColor layout
  attributes.border_pixel = 0;
  attributes.colormap = colormap;
  attributes.override_redirect = config.fullscreen ? True : False;
  attributes.backing_store = Always;  // a hint: the server keeps the frame when covered
  attributes.event_mask = StructureNotifyMask;
  window = XCreateWindow(
      d, root, output_rect[0], output_rect[1], static_cast<unsigned>(output_rect[2]),
      static_cast<unsigned>(output_rect[3]), 0, depth, InputOutput, visual,
      CWBackPixel | CWBorderPixel | CWColormap | CWOverrideRedirect | CWBackingStore | CWEventMask,
      &attributes);

  XStoreName(d, window, config.title.c_str());
  const Atom utf8 = Intern(d, "UTF8_STRING");
  XChangeProperty(d, window, Intern(d, "_NET_WM_NAME"), utf8, 8, PropModeReplace,
                  reinterpret_cast<const unsigned char*>(config.title.data()),
                  static_cast<int>(config.title.size()));
  // Asks a compositor to leave the window unredirected: one copy less between
  // the frame and the panel.
  const long bypass = 1;
  XChangeProperty(d, window, Intern(d, "_NET_WM_BYPASS_COMPOSITOR"), XA_CARDINAL, 32,
                  PropModeReplace, reinterpret_cast<const unsigned char*>(&bypass), 1);
  if (!config.fullscreen) {
    XSizeHints hints{};
    hints.flags = USPosition | USSize;
    hints.x = output_rect[0];
    hints.y = output_rect[1];
    hints.width = output_rect[2];
    hints.height = output_rect[3];
    XSetWMNormalHints(d, window, &hints);
  }

  // The pointer must not be part of the stimulus: an invisible cursor over the window.
  const char no_bits[1] = {0};
  const Pixmap empty = XCreateBitmapFromData(d, window, no_bits, 1, 1);
  XColor black{};
  blank_cursor = XCreatePixmapCursor(d, empty, empty, &black, &black, 0, 0);
  XFreePixmap(d, empty);
  XDefineCursor(d, window, blank_cursor);

  gc = XCreateGC(d, window, 0, nullptr);
  XMapRaised(d, window);
  connection.Sync("creating the stimulus window");

  // Drawing before the window is mapped would be lost; a window manager may
  // take a while for a managed window. An override-redirect one is mapped at once.
  constexpr double kMapTimeout_s = 5.0;
  const double deadline = MonotonicSeconds() + kMapTimeout_s;
  XEvent event;
  while (XCheckTypedWindowEvent(d, window, MapNotify, &event) == 0) {
    const double left_s = deadline - MonotonicSeconds();
    if (left_s <= 0) {
      throw HardwareError(HardwareError::Kind::kTimeout,
                          "X display '" + connection.name() +
                              "': the stimulus window was not mapped within 5 s (is a window "
                              "manager holding it back?)");
    }
    pollfd fd{ConnectionNumber(d), POLLIN, 0};
    poll(&fd, 1, static_cast<int>(std::min(left_s, 0.05) * 1000) + 1);
  }

  image = std::make_unique<ZImage>(&connection, visual, depth, rect[2], rect[3], config.use_shm);

  int event_base = 0, error_base = 0;
  if (XPresentQueryExtension(d, &present_opcode, &event_base, &error_base) == True) {
    for (Pixmap& p : pixmaps) {
      p = XCreatePixmap(d, window, static_cast<unsigned>(rect[2]), static_cast<unsigned>(rect[3]),
                        static_cast<unsigned>(depth));
    }
    present_events = XPresentSelectInput(d, window, PresentCompleteNotifyMask);
    connection.Sync("setting up the Present extension");
  } else {
    present_opcode = -1;
  }
}

double X11Display::Impl::PresentAndWait(Pixmap pixmap) {
  Display* d = connection.get();
  const std::uint32_t serial = ++present_serial;
  XPresentPixmap(d, window, pixmap, serial, None, None, rect[0], rect[1], None, None, None,
                 config.vsync ? 0 : PresentOptionAsync, 0, 0, 0, nullptr, 0);
  XFlush(d);
  // A refresh is at most tens of ms; a second without the event is a server
  // that does not present (a driver that lost its CRTC, say).
  constexpr double kTimeout_s = 1.0;
  const double deadline = MonotonicSeconds() + kTimeout_s;
  for (;;) {
    while (XPending(d) == 0) {
      const double left_s = deadline - MonotonicSeconds();
      if (left_s <= 0) {
        throw HardwareError(HardwareError::Kind::kTimeout,
                            "X display '" + connection.name() +
                                "': the stimulus frame was not presented within 1 s");
      }
      pollfd fd{ConnectionNumber(d), POLLIN, 0};
      poll(&fd, 1, static_cast<int>(std::min(left_s, 0.05) * 1000) + 1);
    }
    XEvent event;
    XNextEvent(d, &event);
    XGenericEventCookie* cookie = &event.xcookie;
    if (event.type != GenericEvent || cookie->extension != present_opcode ||
        XGetEventData(d, cookie) == False) {
      continue;  // configure/map notifications: nothing to act on
    }
    bool done = false;
    double ust_s = 0;
    if (cookie->evtype == PresentCompleteNotify) {
      const auto* complete = static_cast<const XPresentCompleteNotifyEvent*>(cookie->data);
      if (complete->serial_number == serial) {
        done = true;
        ust_s = static_cast<double>(complete->ust) * 1e-6;
        last_msc = complete->msc;
      }
    }
    XFreeEventData(d, cookie);
    if (done) return ust_s;
  }
}

void X11Display::Impl::Fill(const Image& rgb) {
  const int w = rect[2], h = rect[3];
  if (source_width != rgb.width()) {
    source_offsets.resize(static_cast<std::size_t>(w));
    for (int i = 0; i < w; ++i) source_offsets[i] = 3 * NearestSourceIndex(i, w, rgb.width());
    source_width = rgb.width();
  }
  XImage* x = image->get();
  const bool native32 = Native32(x);
  const int rs = layout.red_shift, gs = layout.green_shift, bs = layout.blue_shift;
  int previous_source_row = -1;
  for (int j = 0; j < h; ++j) {
    char* line = x->data + static_cast<std::ptrdiff_t>(j) * x->bytes_per_line;
    const int source_row = NearestSourceIndex(j, h, rgb.height());
    if (source_row == previous_source_row) {
      std::memcpy(line, line - x->bytes_per_line, static_cast<std::size_t>(x->bytes_per_line));
      continue;
    }
    previous_source_row = source_row;
    const std::uint8_t* src = rgb.data() + static_cast<std::size_t>(source_row) * rgb.width() * 3;
    for (int i = 0; i < w; ++i) {
      const std::uint8_t* p = src + source_offsets[i];
      const auto pixel = static_cast<std::uint32_t>((p[0] << rs) | (p[1] << gs) | (p[2] << bs));
      if (native32) {
        std::memcpy(line + 4 * i, &pixel, 4);
      } else {
        XPutPixel(x, i, j, pixel);
      }
    }
  }
}

void X11Display::Impl::Close() {
  Display* d = connection.get();
  image.reset();
  if (present_events != 0) XPresentFreeInput(d, window, present_events);
  for (Pixmap p : pixmaps) {
    if (p != 0) XFreePixmap(d, p);
  }
  if (gc != nullptr) XFreeGC(d, gc);
  if (window != 0) XDestroyWindow(d, window);
  if (blank_cursor != 0) XFreeCursor(d, blank_cursor);
  if (colormap != 0) XFreeColormap(d, colormap);
  XSync(d, False);
}

X11Display::X11Display(X11DisplayConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {
  try {
    impl_->Open();
  } catch (...) {
    impl_->Close();
    throw;
  }
}

X11Display::~X11Display() { impl_->Close(); }

void X11Display::Show(const Image& rgb) {
  if (rgb.channels() != 3 || rgb.empty()) {
    throw std::invalid_argument("X11Display::Show: expected a non-empty RGB image, got " +
                                std::to_string(rgb.width()) + "x" + std::to_string(rgb.height()) +
                                "x" + std::to_string(rgb.channels()));
  }
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Impl& m = *impl_;
  Display* d = m.connection.get();
  while (XPending(d) > 0) {  // configure/map notifications: nothing to act on
    XEvent event;
    XNextEvent(d, &event);
  }
  m.Fill(rgb);
  const auto w = static_cast<unsigned>(m.rect[2]), h = static_cast<unsigned>(m.rect[3]);
  XResetScreenSaver(d);  // a blanked screen would be a black stimulus
  // Into a pixmap to present, or straight into the window without Present.
  const bool present = m.present_opcode >= 0;
  const Drawable target = present ? m.pixmaps[m.next_pixmap] : m.window;
  const int x = present ? 0 : m.rect[0], y = present ? 0 : m.rect[1];
  if (m.image->uses_shm()) {
    XShmPutImage(d, target, m.gc, m.image->get(), 0, 0, x, y, w, h, False);
  } else {
    XPutImage(d, target, m.gc, m.image->get(), 0, 0, x, y, w, h);
  }
  if (present) {
    // The server copies the shared segment into the pixmap before it
    // executes the present, and answers PresentComplete after that: the next
    // Fill may overwrite the segment once it is in.
    const double ust_s = m.PresentAndWait(m.pixmaps[m.next_pixmap]);
    m.next_pixmap ^= 1;
    // Any error the server sent about the drawing or the presentation.
    m.connection.Sync("presenting the frame");
    // The server's UST is this machine's CLOCK_MONOTONIC only when the server
    // runs here (MIT-SHM in use says so); a remote one's is its own.
    m.presented_s = m.image->uses_shm() ? ust_s : MonotonicSeconds();
    return;
  }
  // After XSync the server has executed the drawing (and is done reading the
  // shared segment, so the next Fill may overwrite it).
  m.connection.Sync("drawing the frame");
  m.presented_s = MonotonicSeconds();
}

double X11Display::PresentationTime_s() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->presented_s;
}

std::uint64_t X11Display::PresentedMsc() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->last_msc;
}

PixelRect X11Display::ScreenRect() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const Impl& m = *impl_;
  Display* d = m.connection.get();
  int x = 0, y = 0;
  Window child = 0;
  XTranslateCoordinates(d, m.window, DefaultRootWindow(d), m.rect[0], m.rect[1], &x, &y, &child);
  return {x, y, m.rect[2], m.rect[3]};
}

std::string X11Display::DisplayName() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->connection.name();
}

std::string X11Display::OutputName() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->output_name;
}

bool X11Display::UsesShm() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->image->uses_shm();
}

std::string X11Display::Describe() const {
  const PixelRect on_screen = ScreenRect();
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const Impl& m = *impl_;
  return "X11 display '" + m.connection.name() + "', " +
         (m.output_name.empty() ? std::string("whole screen") : "output '" + m.output_name + "'") +
         " " + RectText(m.output_rect) + ", frame into " + RectText(on_screen) +
         " (root coordinates), " + (m.config.fullscreen ? "fullscreen" : "windowed") + ", " +
         (m.image->uses_shm() ? "MIT-SHM" : "XPutImage") +
         (m.present_opcode < 0
              ? "; no Present extension: presentation time = the server has drawn it (XSync), "
                "not a vblank"
          : m.config.vsync ? "; Present at vblank (vsync), presentation time = its UST"
                           : "; Present at once (no vsync, may tear), presentation time = "
                             "its UST");
}

// ---------------------------------------------------------------------------

struct X11ScreenSource::Impl {
  explicit Impl(const X11ScreenSourceConfig& config) : connection(config.display_name) {
    Display* d = connection.get();
    const int screen = DefaultScreen(d);
    root = RootWindow(d, screen);
    Visual* visual = DefaultVisual(d, screen);
    if (visual->c_class != TrueColor ||
        !LayoutFromMasks(visual->red_mask, visual->green_mask, visual->blue_mask, &layout)) {
      throw HardwareError(HardwareError::Kind::kNoDevice,
                          "X display '" + connection.name() +
                              "': reading the screen needs a TrueColor root visual with 8 bits "
                              "a channel (e.g. Xvfb -screen 0 1280x1024x24)");
    }
    const PixelRect screen_rect = RootRect(d);
    rect = config.rect_px == PixelRect{-1, -1, -1, -1}
               ? screen_rect
               : ResolveRect(config.rect_px, screen_rect[2], screen_rect[3], "the root window");
    if (config.use_shm) {
      shm_image = std::make_unique<ZImage>(&connection, visual, DefaultDepth(d, screen), rect[2],
                                           rect[3], true);
      if (!shm_image->uses_shm()) shm_image.reset();  // a remote server: over the socket
    }
    grab = Image(rect[2], rect[3], 3);
  }

  void Grab();

  std::mutex mutex;
  Connection connection;  // Xlib calls on it only under `mutex`
  Window root = 0;
  ChannelLayout layout;
  PixelRect rect{};
  std::unique_ptr<ZImage> shm_image;  // null: XGetImage over the socket
  Image grab;
  Image last;
  std::uint64_t generation = 0;
};

void X11ScreenSource::Impl::Grab() {
  Display* d = connection.get();
  // Over the socket XGetImage, not XGetSubImage into a kept image: the latter
  // copies pixel by pixel inside Xlib (55 ms for 1024 x 1024 against 2.5 ms).
  struct DestroyImage {
    void operator()(XImage* image) const { XDestroyImage(image); }
  };
  std::unique_ptr<XImage, DestroyImage> fetched;
  bool ok = false;
  if (shm_image != nullptr) {
    ok = XShmGetImage(d, root, shm_image->get(), rect[0], rect[1], AllPlanes) != 0;
  } else {
    fetched.reset(XGetImage(d, root, rect[0], rect[1], static_cast<unsigned>(rect[2]),
                            static_cast<unsigned>(rect[3]), AllPlanes, ZPixmap));
    ok = fetched != nullptr;
  }
  connection.Sync("reading the screen " + RectText(rect));
  if (!ok) {
    throw HardwareError(
        HardwareError::Kind::kIo,
        "X display '" + connection.name() + "': reading the screen " + RectText(rect) + " failed");
  }
  XImage* x = shm_image != nullptr ? shm_image->get() : fetched.get();
  const bool native32 = Native32(x);
  const int rs = layout.red_shift, gs = layout.green_shift, bs = layout.blue_shift;
  std::uint8_t* out = grab.data();
  for (int j = 0; j < rect[3]; ++j) {
    const char* line = x->data + static_cast<std::ptrdiff_t>(j) * x->bytes_per_line;
    for (int i = 0; i < rect[2]; ++i) {
      std::uint32_t pixel = 0;
      if (native32) {
        std::memcpy(&pixel, line + 4 * i, 4);
      } else {
        pixel = static_cast<std::uint32_t>(XGetPixel(x, i, j));
      }
      *out++ = static_cast<std::uint8_t>(pixel >> rs);
      *out++ = static_cast<std::uint8_t>(pixel >> gs);
      *out++ = static_cast<std::uint8_t>(pixel >> bs);
    }
  }
}

X11ScreenSource::X11ScreenSource(X11ScreenSourceConfig config)
    : impl_(std::make_unique<Impl>(config)) {}

X11ScreenSource::X11ScreenSource(const X11Display& display)
    : X11ScreenSource(X11ScreenSourceConfig{display.DisplayName(), display.ScreenRect()}) {}

X11ScreenSource::~X11ScreenSource() = default;

bool X11ScreenSource::Latest(Image* out, std::uint64_t* generation) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Impl& m = *impl_;
  m.Grab();
  if (m.last.empty() || std::memcmp(m.grab.data(), m.last.data(), m.grab.size_bytes()) != 0) {
    std::swap(m.grab, m.last);
    if (m.grab.empty()) m.grab = Image(m.rect[2], m.rect[3], 3);
    ++m.generation;
  }
  if (*generation == m.generation) return false;
  *out = m.last;
  *generation = m.generation;
  return true;
}

PixelRect X11ScreenSource::rect_px() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->rect;
}

bool X11ScreenSource::UsesShm() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->shm_image != nullptr;
}

}  // namespace beeloop::hardware
