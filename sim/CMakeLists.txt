# Host-side plant emulator (full WMR dynamics, drivers, localisation). Never linked into firmware.
