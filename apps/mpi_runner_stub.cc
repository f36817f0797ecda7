// The stand-in for mpi_runner.cc in builds without MPI: one process.
#include <cstdlib>

#include "mpi_runner.h"

namespace lostplot::cli {

bool LaunchedByMpiLauncher() {
  for (const char* name :
       {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"}) {
    if (std::getenv(name) != nullptr) return true;
  }
  return false;
}

Status ShareFromRoot(const Status& status, std::string*) { return status; }

Status GetMpiWorld(MpiWorld* world) {
  *world = MpiWorld();
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"}) {
    const char* value = std::getenv(name);
    if (value != nullptr && std::atoi(value) > 1) {
      return Status::Unavailable(
          "started by an MPI launcher with " + std::string(value) +
          " ranks, but this lostplot was built without MPI (install "
          "libopenmpi-dev and rebuild, or run one process)");
    }
  }
  return Status::Ok();
}

Status RunMpiWorkQueue(std::size_t tasks, const MpiTask& work,
                       const MpiCollect& collect) {
  for (std::size_t i = 0; i < tasks; ++i) {
    std::string payload;
    const Status status = work(i, &payload);
    collect(i, status, &payload);
  }
  return Status::Ok();
}

Status GatherToRoot(const std::string& mine,
                    const std::function<Status(int, std::string*)>& on_root) {
  std::string text = mine;
  return on_root(0, &text);
}

}  // namespace lostplot::cli
