#pragma once
/// One open link to a bridge board, shared by the plugins of a run that name
/// the same board: board_flow and board_hover on one serial device (or on
/// the emulated board) talk over one port, as they would to one physical
/// board. The first Open starts the link (and, for the emulated board, the
/// board); the last holder's release closes it. The plugins of a run step in
/// turn on the loop's thread, so each request and its reply stay together.

#include <memory>
#include <string>

#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/firefly_link.hpp"
#include "beeloop/hardware/mcu_emulator.hpp"

namespace beeloop::hardware {

/// Where a board is, as the board plugins' `transport`, `device` and `baud` say.
struct BoardEndpoint {
  /// The board a sensor of the run reads (centeye_firefly's, through Attach)
  /// when there is one; else the emulated board. What `transport: auto` means.
  bool sensors_board = false;
  bool emulated = true;  ///< the emulated board (the firmware core on a pty), or a serial device
  std::string device;    ///< the serial device (not emulated)
  int baud = static_cast<int>(firmware::kLinkBaud);
  /// The emulated board's link faults: the first opener's (a board shared by
  /// two plugins has one link, with one set of faults).
  LinkFaults faults;
  double connect_timeout_s = 1.0;
  /// The firmware the caller needs, at least (0.3: flow and the hover law).
  int min_firmware_major = 0;
  int min_firmware_minor = 3;
};

class SharedBoard {
 public:
  /// The open board at `endpoint`, or a newly opened and identified one.
  /// Throws HardwareError (kNoDevice, kTimeout, kProtocol) naming the device,
  /// and kProtocol when its firmware is older than the endpoint asks.
  static std::shared_ptr<SharedBoard> Open(const BoardEndpoint& endpoint);

  /// Registers the link of a board that another part of the run opened and
  /// owns (the centeye_firefly sensor's FireflyDevice: "emulated" for its
  /// emulated bench, else its device path), so that the board plugins naming
  /// the same board use that link and the board's chip; a key already open
  /// keeps its board (the first sensor's). The owner calls Detach before it
  /// closes the link; a holder's link() then throws.
  static std::shared_ptr<SharedBoard> Attach(const std::string& key, FireflyLink* link,
                                             const firmware::IdentifyPayload& identify);
  /// The owner of an attached link closes it: later link() calls throw
  /// HardwareError kDisconnected.
  void Detach();

  ~SharedBoard();
  SharedBoard(const SharedBoard&) = delete;
  SharedBoard& operator=(const SharedBoard&) = delete;

  /// Throws HardwareError kDisconnected once an attached link's owner closed it.
  [[nodiscard]] FireflyLink& link();
  /// The board's link is the sensor's (Attach): it reads the chip each tick,
  /// and its flow can be computed on board from the frames it reads.
  [[nodiscard]] bool reads_the_sensor() const { return attached_; }
  [[nodiscard]] const firmware::IdentifyPayload& identify() const { return identify_; }
  /// "emulated" or the device path: what two endpoints share by.
  [[nodiscard]] const std::string& key() const { return key_; }
  [[nodiscard]] std::string FirmwareVersion() const;

 private:
  SharedBoard() = default;
  std::string key_;
  std::unique_ptr<McuEmulator> board_;  // declared before the link: outlives it
  std::unique_ptr<FireflyLink> owned_link_;
  FireflyLink* link_ = nullptr;  ///< owned_link_, or the attached owner's
  bool attached_ = false;
  firmware::IdentifyPayload identify_;
};

}  // namespace beeloop::hardware
