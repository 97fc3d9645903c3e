#pragma once
// The host side of the rig, for users who want all of it (docs/rig.md): one header per concept,
// included here.
//   duav/rig_calibration.hpp  ADC counts <-> altitude and thrust (Table 5)
//   duav/rig_transport.hpp    the byte stream and clock under the protocol link
//   duav/serial_port.hpp      the termios port (a RigTransport) and the one-pilot lock
//   duav/rig_link.hpp         the protocol link and its counters
//   duav/rig_config.hpp       RigParams: the hardware: section and the command line
//   duav/rig_process.hpp      RigProcess, the rig as a duav::Process
//   duav/realtime.hpp         SCHED_FIFO and locked memory for a real-time thread
// The in-memory transport to an emulated Arduino in virtual time is duav/rig_virtual_link.hpp.

#include "duav/realtime.hpp"
#include "duav/rig_calibration.hpp"
#include "duav/rig_config.hpp"
#include "duav/rig_link.hpp"
#include "duav/rig_process.hpp"
#include "duav/rig_transport.hpp"
#include "duav/serial_port.hpp"
