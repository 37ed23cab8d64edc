// The ranks of a sweep: the processes of any command (tools/cli/mpi_context.h).
#pragma once

#include "tools/cli/mpi_context.h"

namespace aerobatch::cli {

using SweepRanks = MpiRanks;

}  // namespace aerobatch::cli
