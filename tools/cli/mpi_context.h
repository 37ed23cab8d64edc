// The processes of a command: this one alone, or the ranks of an MPI job (`mpirun -np R aerobatch
// sweep|worlds|render|track ...`, or srun). MPI is used only when the program was built with it
// (AEROBATCH_MPI) and was launched by an MPI launcher (its environment says so), so a plain run of
// an MPI build is the single-process path unchanged. Rank 0 does all file I/O; the others compute
// their share and send it to rank 0 (sweep: the run records, sweep_plan.h; worlds, render, track:
// batch_mpi.h).
#pragma once

#include <cstdint>
#include <string>

#include "host/backend.h"

namespace aerobatch::cli {

class MpiRanks {
 public:
  // Starts MPI when launched under it (MPI_Init), else a job of one.
  MpiRanks();
  ~MpiRanks();  // MPI_Finalize
  MpiRanks(const MpiRanks&) = delete;
  MpiRanks& operator=(const MpiRanks&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  int local_rank() const { return local_rank_; }  // rank among the ranks of this machine
  bool mpi() const { return mpi_; }

  // One GPU per rank where GPUs exist: device local_rank % device count (before any other CUDA
  // call of this process). Returns the device chosen, or -1 (no CUDA, or no device).
  int select_local_device();

  // Rank 0's `text` on every rank.
  void broadcast(std::string& text) const;
  // Point to point, in order between a pair of ranks (MPI's non-overtaking rule).
  void send(int to, const std::string& text) const;
  std::string receive(int from) const;
  // Raw bytes, point to point: the receiver knows `bytes` (both sides compute it).
  void send_bytes(int to, const void* data, uint64_t bytes) const;
  void receive_bytes(int from, void* data, uint64_t bytes) const;
  // Ends every rank of the job (a failure rank 0 cannot report to the others); no-op alone.
  void abort(int code) const;

 private:
  int rank_ = 0, size_ = 1, local_rank_ = 0;
  bool mpi_ = false;
};

// Whether this build can run on MPI.
bool built_with_mpi();

}  // namespace aerobatch::cli
