// The exit statuses of every program of the tree (firmware, emulator, simulator, tools): one table, also
// in the README. A program returns one of these from main(); a status that does not apply to a program is
// never returned by it.
//
//   | status | name              | meaning                                                                 |
//   |--------|-------------------|-------------------------------------------------------------------------|
//   | 0      | kOk               | done: the run ended as asked (all cycles, or stopped by SIGINT/SIGTERM) |
//   | 1      | kRuntimeError     | runtime error: a bus, file or output could not be opened or written     |
//   | 2      | kUsage            | usage or configuration error: a bad option, value or file (one line)    |
//   | 3      | kPlantLost        | the plant (lockstep partner) stopped answering                          |
//   | 4      | kNeverDrove       | the run ended without driving, or in a latched fault / unreset EStop    |
//   | 5      | kDiverged         | the closed loop diverged, chattered at the limit or its estimates ran away |
//   | 128+N  | signal_status(N)  | ended by signal N (other than SIGINT/SIGTERM) after the motors were off |
#pragma once

namespace wmr::util {

enum ExitStatus : int {
  kExitOk = 0,
  kExitRuntimeError = 1,
  kExitUsage = 2,
  kExitPlantLost = 3,
  kExitNeverDrove = 4,
  kExitDiverged = 5,
};

// The shell's convention for a process ended by signal `signo`: 128 + signo.
[[nodiscard]] constexpr int signal_exit_status(int signo) { return 128 + signo; }

}  // namespace wmr::util
