// MPI for the lostplot executable: a work queue over the ranks of one
// `mpirun -np N lostplot ...` (or `srun`) job. Only mpi_runner.cc calls MPI;
// it is compiled when CMake finds MPI (option LOSTPLOT_MPI), else
// mpi_runner_stub.cc stands in and reports a single process.
//
// The queue: rank 0 hands out task indexes one at a time (dynamic load
// balancing: a rank asks for its next task when it finishes one, so long and
// short flights spread evenly) and computes tasks itself on a second thread.
// Every result comes back to rank 0, which passes it to `collect` on its main
// thread, in completion order. A task that fails is reported with its status
// and the queue goes on: no rank hangs or stops because another's task
// failed. (A rank that crashes ends the job, as MPI does.)
#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include "lostplot/base/status.h"

namespace lostplot::cli {

// This process's place among the MPI ranks.
struct MpiWorld {
  int rank = 0;
  int size = 1;
  bool root() const { return rank == 0; }
};

// The world of this process: {0, 1} unless an MPI launcher started it (its
// environment says so), in which case MPI is initialized on the first call
// and finalized at exit. Fails (Unavailable) when a launcher started several
// ranks but this build has no MPI.
Status GetMpiWorld(MpiWorld* world);

// Whether an MPI launcher (mpirun, srun) started this process: its
// environment has the launcher's rank variables. Initializes nothing.
bool LaunchedByMpiLauncher();

// Computes task `index` into `payload` (bytes to send to rank 0). Runs on
// every rank; on rank 0 on a second thread, so it must not touch state that
// `collect` uses without a lock.
using MpiTask = std::function<Status(std::size_t index, std::string* payload)>;
// Takes the result of task `index` on rank 0's main thread.
using MpiCollect = std::function<void(std::size_t index, const Status& status,
                                      std::string* payload)>;

// Runs tasks 0 .. tasks - 1 over every rank as described above. Returns when
// every task is done; on rank 0 after `collect` saw every result. Fails only
// when MPI itself fails; task failures go to `collect`.
Status RunMpiWorkQueue(std::size_t tasks, const MpiTask& work,
                       const MpiCollect& collect);

// Sends `mine` from every rank to rank 0, where `on_root` takes each rank's
// text in rank order (rank 0's own first), one at a time. Collective.
Status GatherToRoot(
    const std::string& mine,
    const std::function<Status(int rank, std::string* text)>& on_root);

// Passes rank 0's `status` and `payload` to every rank: on rank 0 returns
// `status`; elsewhere sets *payload and returns rank 0's status. Collective;
// lets rank 0 stop every rank cleanly after a check only it makes.
Status ShareFromRoot(const Status& status, std::string* payload);

}  // namespace lostplot::cli
