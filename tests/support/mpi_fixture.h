// A CLI test fixture that also runs the built aerobatch under mpirun (tests of the MPI paths).
#pragma once

#include <sys/wait.h>
#include <cstdlib>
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
    CliRun r;
    // Open MPI wants consent to run as root (CI containers) and to start more ranks than cores
    // (CI has 2); one OpenMP thread per rank keeps 3 ranks on 2 cores from fighting. The
    // variables mean nothing to other MPIs.
    r.command =
        "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
        "OMPI_MCA_rmaps_base_oversubscribe=1 OMP_NUM_THREADS=1 " +
        env + " " + shell_quote(AEROBATCH_MPIEXEC) + " -np " + std::to_string(ranks) + " " +
        shell_quote(AEROBATCH_CLI_PATH);
    for (const std::string& a : args) r.command += " " + shell_quote(a);
    const auto o = root_ / "log" / "mpi_stdout.txt", e = root_ / "log" / "mpi_stderr.txt";
    const int status = std::system(
        (r.command + " >" + shell_quote(o.string()) + " 2>" + shell_quote(e.string())).c_str());
    r.exit_code = (status != -1 && WIFEXITED(status)) ? WEXITSTATUS(status) : -1;
    r.out = read_text(o);
    r.err = read_text(e);
    return r;
  }
};

}  // namespace aerobatch::testing
