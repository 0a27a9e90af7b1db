#include "beeloop/hardware/shared_board.hpp"

#include <fmt/format.h>

#include <map>
#include <mutex>

#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/serial_port.hpp"
#include "beeloop/sensors/default_lut.hpp"

namespace beeloop::hardware {
namespace {

std::mutex& RegistryMutex() {
  static std::mutex mutex;
  return mutex;
}
std::map<std::string, std::weak_ptr<SharedBoard>>& Registry() {
  static std::map<std::string, std::weak_ptr<SharedBoard>> boards;
  return boards;
}

}  // namespace

std::shared_ptr<SharedBoard> SharedBoard::Open(const BoardEndpoint& endpoint) {
  std::unique_lock lock(RegistryMutex());
  if (endpoint.sensors_board) {
    for (auto& [name, entry] : Registry()) {
      if (auto open = entry.lock(); open && open->attached_) return open;
    }
  }
  const std::string key = endpoint.emulated ? std::string("emulated") : endpoint.device;
  if (auto open = Registry()[key].lock()) return open;
  std::shared_ptr<SharedBoard> board(new SharedBoard());
  board->key_ = key;
  std::string path = endpoint.device;
  if (endpoint.emulated) {
    ChipEmulatorConfig chip;
    chip.lut = sensors::SharedDefaultLut();
    board->board_ = std::make_unique<McuEmulator>(chip, nullptr, endpoint.faults);
    board->board_->Start();
    path = board->board_->device_path();
  }
  board->owned_link_ = std::make_unique<FireflyLink>(SerialPort::Open(path, endpoint.baud));
  board->link_ = board->owned_link_.get();
  board->identify_ = board->link_->Identify(endpoint.connect_timeout_s);
  const auto& id = board->identify_;
  if (id.firmware_major < endpoint.min_firmware_major ||
      (id.firmware_major == endpoint.min_firmware_major &&
       id.firmware_minor < endpoint.min_firmware_minor)) {
    throw HardwareError(
        HardwareError::Kind::kProtocol,
        fmt::format("the board on {} runs firmware {}, older than the {}.{} this needs (flow "
                    "and the hover law came in 0.3): flash this beeloop's "
                    "(scripts/beeloop.sh firmware)",
                    endpoint.emulated ? std::string("the emulated bench") : endpoint.device,
                    board->FirmwareVersion(), endpoint.min_firmware_major,
                    endpoint.min_firmware_minor));
  }
  Registry()[key] = board;
  return board;
}

std::shared_ptr<SharedBoard> SharedBoard::Attach(const std::string& key, FireflyLink* link,
                                                 const firmware::IdentifyPayload& identify) {
  std::lock_guard lock(RegistryMutex());
  std::shared_ptr<SharedBoard> board(new SharedBoard());
  board->key_ = key;
  board->link_ = link;
  board->attached_ = true;
  board->identify_ = identify;
  // The first sensor on a key keeps it (a second emulated bench in a run's
  // further sensors is not shared): every board plugin then finds the same link.
  if (Registry()[key].expired()) Registry()[key] = board;
  return board;
}

void SharedBoard::Detach() {
  std::lock_guard lock(RegistryMutex());
  link_ = nullptr;
  auto& entry = Registry()[key_];
  if (entry.lock().get() == this) entry.reset();
}

FireflyLink& SharedBoard::link() {
  if (link_ == nullptr) {
    throw HardwareError(HardwareError::Kind::kDisconnected,
                        fmt::format("the link to the board ({}) was closed with the sensor that "
                                    "opened it",
                                    key_));
  }
  return *link_;
}

SharedBoard::~SharedBoard() {
  owned_link_.reset();
  if (board_) board_->Stop();
}

std::string SharedBoard::FirmwareVersion() const {
  return fmt::format("{}.{}.{}", identify_.firmware_major, identify_.firmware_minor,
                     identify_.firmware_patch);
}

}  // namespace beeloop::hardware
