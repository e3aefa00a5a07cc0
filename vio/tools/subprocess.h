// Finding and running another Canopy program as a child process (no shell): how the replay
// runs canopy_track, so that OpenCV is loaded only by the program that needs it.
#pragma once

#include <string>
#include <vector>

#include "core/common/expected.h"

namespace canopy::vio {

// The executable `name`: the file of that name in the folder of this process's own executable
// (/proc/self/exe), else the first one found on PATH. kNotFound naming the places searched.
Expected<std::string> findProgram(const std::string& name);

// Runs argv[0] (a path; PATH is not searched) with the arguments argv[1..] and this process's
// environment, and waits for it. The child's stdout goes to this process's stderr, so a caller
// that prints its own results on stdout keeps it clean. Ok when the child exits with status 0;
// otherwise kFailedPrecondition naming the command line and the exit status or signal
// (kNotFound when the program cannot be started at all).
Status runProgram(const std::vector<std::string>& argv);

// argv joined by spaces, for messages.
std::string commandLine(const std::vector<std::string>& argv);

}  // namespace canopy::vio
