// A CLI test fixture that also runs the built aerobatch under mpirun (tests of the MPI paths).
#pragma once

#include <string>
#include <vector>

#include "tests/support/cli_fixture.h"

#ifndef AEROBATCH_MPIEXEC
#error "AEROBATCH_MPIEXEC must name mpirun"
#endif

namespace aerobatch::testing {

class MpiCliFixture : public CliFixture {
 protected:
  // `env` (VAR=VALUE ...) mpirun -np `ranks` aerobatch `args`
  CliRun mpirun(int ranks, const std::vector<std::string>& args,
                const std::string& env = "") const {
    // Open MPI wants consent to run as root (CI containers) and to start more ranks than cores
    // (CI has 2); one OpenMP thread per rank keeps 3 ranks on 2 cores from fighting. The
    // variables mean nothing to other MPIs.
    std::string command =
        "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
        "OMPI_MCA_rmaps_base_oversubscribe=1 OMP_NUM_THREADS=1 " +
        env + " " + shell_quote(AEROBATCH_MPIEXEC) + " -np " + std::to_string(ranks) + " " +
        shell_quote(AEROBATCH_CLI_PATH);
    for (const std::string& a : args) command += " " + shell_quote(a);
    return run_command(command, "mpi_");
  }
};

}  // namespace aerobatch::testing
