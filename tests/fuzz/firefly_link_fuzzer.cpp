// libFuzzer target: the host side of the bridge-board link (FireflyLink,
// hardware/src/firefly_link.cpp): frame decoding, stale-answer and sequence
// accounting, Identify and SetMode answers, over a real pseudo-terminal opened
// by SerialPort the way a bench opens a board.
//
// The first byte picks the call (0: RequestFrame then ReceiveFrame until the
// bytes run out, 1: Identify, 2: SetMode); the rest is what "the board" sends.
// Documented outcome: HardwareError (a timeout, a refused mode, a protocol
// error). Findings: any other exception, a crash or sanitizer report, and a
// delivered frame whose pixels disagree with its geometry.

#include <fcntl.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <string>

#include "beeloop/hardware/firefly_link.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/serial_port.hpp"
#include "fuzz_support.hpp"

namespace hw = beeloop::hardware;
namespace fw = beeloop::firmware;

namespace {

int g_master = -1;
int g_slave = -1;  // held open so that the pty never hangs up between inputs
std::string g_slave_name;

// Short: every input ends with one wait that finds nothing more. Long enough
// for the kernel to move written bytes to the slave side.
constexpr double kPoll_s = 0.001;

void DrainMaster() {
  std::uint8_t sink[4096];
  while (::read(g_master, sink, sizeof sink) > 0) {
  }
}

std::size_t PendingOnSlave() {
  int n = 0;
  if (::ioctl(g_slave, FIONREAD, &n) != 0) beeloop::fuzz::Finding("FIONREAD on the pty failed");
  return static_cast<std::size_t>(n);
}

// Writes what the pty takes now (it holds a few KiB); returns the new offset.
std::size_t WriteSome(const std::uint8_t* data, std::size_t size, std::size_t offset) {
  if (offset == size) return offset;
  const ssize_t n = ::write(g_master, data + offset, size - offset);
  if (n < 0 && errno != EAGAIN) beeloop::fuzz::Finding("write to the pty master failed");
  return n > 0 ? offset + static_cast<std::size_t>(n) : offset;
}

void CheckFrame(const hw::LinkFrame& frame) {
  if (frame.pixels.size() != std::size_t{frame.info.rows} * frame.info.cols) {
    beeloop::fuzz::Finding("a delivered frame of " + std::to_string(frame.info.rows) + " x " +
                           std::to_string(frame.info.cols) + " holds " +
                           std::to_string(frame.pixels.size()) + " pixels");
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  char name[256];
  if (::openpty(&g_master, &g_slave, name, nullptr, nullptr) != 0) {
    beeloop::fuzz::Finding("openpty failed: the link target needs /dev/ptmx");
  }
  g_slave_name = name;
  ::fcntl(g_master, F_SETFL, ::fcntl(g_master, F_GETFL) | O_NONBLOCK);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int call = data[0] % 3;
  ++data;
  --size;
  // A fresh link per input, on the same pty emptied of what the last one left.
  ::tcflush(g_slave, TCIFLUSH);
  DrainMaster();
  try {
    // Opened before any byte is written: raw mode must be set before the line discipline sees them.
    hw::FireflyLink link(hw::SerialPort::Open(g_slave_name, 115200));
    std::size_t offset = WriteSome(data, size, 0);
    if (call == 1) {
      (void)link.Identify(kPoll_s);
    } else if (call == 2) {
      fw::SetModePayload mode;
      mode.rows = 8;
      mode.cols = 8;
      link.SetMode(mode, kPoll_s);
    } else {
      link.RequestFrame();
      hw::LinkFrame frame;
      for (;;) {
        DrainMaster();  // the requests the link sends
        if (link.ReceiveFrame(&frame, kPoll_s)) {
          CheckFrame(frame);
          continue;
        }
        if (offset == size && PendingOnSlave() == 0) break;
        offset = WriteSome(data, size, offset);
      }
    }
  } catch (const hw::HardwareError&) {
    return 0;
  } catch (const std::exception& e) {
    beeloop::fuzz::UndocumentedException(e);
  }
  return 0;
}
