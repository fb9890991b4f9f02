// The virtual-session builder now lives in motion/mocap/virtual_session.h (shared with
// CalibrationService); these names keep the command files' spelling.
#pragma once

#include "motion/mocap/virtual_session.h"

namespace ambulo::cli::calibration {

using motion::mocap::BuildVirtualSession;
using motion::mocap::KinectJointForSegment;
using motion::mocap::LocationForSegment;
using motion::mocap::VirtualSensor;
using motion::mocap::VirtualSessionOptions;

}  // namespace ambulo::cli::calibration
