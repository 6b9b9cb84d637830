# Host-side tools around the system: recording, replay, reports, plots.
