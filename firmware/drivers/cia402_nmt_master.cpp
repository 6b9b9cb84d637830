#include "firmware/drivers/cia402_nmt_master.hpp"

#include "hal/protocol/canopen.hpp"

namespace wmr::drivers {

namespace co = hal::canopen;

hal::CanFrame cia402_nmt_frame(Cia402NmtCommand c, std::uint8_t node) {
  switch (c) {
    case Cia402NmtCommand::kResetCommunication:
      return co::nmt(co::NmtCommand::kResetCommunication, node);
    case Cia402NmtCommand::kStart:
      return co::nmt(co::NmtCommand::kStart, node);
    case Cia402NmtCommand::kStop:
      return co::nmt(co::NmtCommand::kStop, node);
  }
  return co::nmt(co::NmtCommand::kStop, node);
}

void Cia402NmtSlaveView::on_heartbeat(std::uint8_t s, bool answered) {
  if (answered) {
    state_ = s;
    state_valid_ = true;
  }
  if (started_ && s == static_cast<std::uint8_t>(co::NmtState::kBootUp)) bootup_after_start_ = true;
}

bool Cia402NmtSlaveView::left_operational() const {
  return bootup_after_start_ || (state_valid_ && state_ != static_cast<std::uint8_t>(co::NmtState::kOperational));
}

}  // namespace wmr::drivers
