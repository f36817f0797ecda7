// The MPI work queue (mpi_runner.h). The only unit that calls MPI.
//
// Messages: a worker sends kTagResult messages to rank 0 (the first, with
// index -1, says it is ready); rank 0 answers each with a kTagTask message
// holding the next task index, or -1 when none is left. Waits are MPI_Test
// loops with short sleeps, so that a waiting rank does not spin on a core a
// computing rank needs (OpenMPI's blocking calls busy-poll).
#include "mpi_runner.h"

#include <mpi.h>

#include <chrono>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

namespace lostplot::cli {
namespace {

constexpr int kTagResult = 1;
constexpr int kTagTask = 2;
constexpr int kTagGather = 3;
constexpr int kTagShare = 4;
constexpr auto kPollSleep = std::chrono::microseconds(200);

// Initializes MPI once and finalizes it at exit.
class MpiSession {
 public:
  static MpiSession& Get() {
    static MpiSession session;
    return session;
  }
  ~MpiSession() {
    int finalized = 0;
    if (initialized_ && MPI_Finalized(&finalized) == MPI_SUCCESS &&
        !finalized) {
      MPI_Finalize();
    }
  }
  Status Init(MpiWorld* world) {
    if (!initialized_) {
      int provided = 0;
      if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) !=
          MPI_SUCCESS) {
        return Status::Unavailable("MPI_Init_thread failed");
      }
      initialized_ = true;
      MPI_Comm_rank(MPI_COMM_WORLD, &world_.rank);
      MPI_Comm_size(MPI_COMM_WORLD, &world_.size);
    }
    *world = world_;
    return Status::Ok();
  }

 private:
  bool initialized_ = false;
  MpiWorld world_;
};

// Waits for `request` without spinning a core.
void Wait(MPI_Request* request) {
  int done = 0;
  while (true) {
    MPI_Test(request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(kPollSleep);
  }
}

void SendBytes(const std::string& bytes, int destination, int tag) {
  MPI_Request request;
  MPI_Isend(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, destination,
            tag, MPI_COMM_WORLD, &request);
  Wait(&request);
}

// Receives one message of `tag` from `source` (or MPI_ANY_SOURCE) into
// `bytes`, waiting politely; returns the sender.
int ReceiveBytes(int source, int tag, std::string* bytes) {
  MPI_Status status;
  int flag = 0;
  while (true) {
    MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &status);
    if (flag) break;
    std::this_thread::sleep_for(kPollSleep);
  }
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  bytes->assign(static_cast<std::size_t>(count), '\0');
  MPI_Recv(bytes->data(), count, MPI_BYTE, status.MPI_SOURCE, tag,
           MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return status.MPI_SOURCE;
}

// A result message: int64 index, int32 code, uint32 message length, the
// message, then the payload.
std::string EncodeResult(std::int64_t index, const Status& status,
                         const std::string& payload) {
  const std::int32_t code = static_cast<std::int32_t>(status.code());
  const std::uint32_t length =
      static_cast<std::uint32_t>(status.message().size());
  std::string bytes(sizeof(index) + sizeof(code) + sizeof(length), '\0');
  std::memcpy(bytes.data(), &index, sizeof(index));
  std::memcpy(bytes.data() + sizeof(index), &code, sizeof(code));
  std::memcpy(bytes.data() + sizeof(index) + sizeof(code), &length,
              sizeof(length));
  bytes += status.message();
  bytes += payload;
  return bytes;
}

bool DecodeResult(const std::string& bytes, std::int64_t* index, Status* status,
                  std::string* payload) {
  std::int32_t code = 0;
  std::uint32_t length = 0;
  const std::size_t head = sizeof(*index) + sizeof(code) + sizeof(length);
  if (bytes.size() < head) return false;
  std::memcpy(index, bytes.data(), sizeof(*index));
  std::memcpy(&code, bytes.data() + sizeof(*index), sizeof(code));
  std::memcpy(&length, bytes.data() + sizeof(*index) + sizeof(code),
              sizeof(length));
  if (bytes.size() < head + length) return false;
  const std::string message = bytes.substr(head, length);
  switch (static_cast<StatusCode>(code)) {
    case StatusCode::kOk:
      *status = Status::Ok();
      break;
    case StatusCode::kInvalidArgument:
      *status = Status::Invalid(message);
      break;
    case StatusCode::kInputError:
      *status = Status::Input(message);
      break;
    case StatusCode::kConfigError:
      *status = Status::Config(message);
      break;
    case StatusCode::kOutputError:
      *status = Status::Output(message);
      break;
    case StatusCode::kUnavailable:
      *status = Status::Unavailable(message);
      break;
    default:
      return false;
  }
  *payload = bytes.substr(head + length);
  return true;
}

// Runs `work` and checks that its payload fits one MPI message.
Status RunTask(const MpiTask& work, std::size_t index, std::string* payload) {
  Status status = work(index, payload);
  if (status.ok() && payload->size() > static_cast<std::size_t>(INT_MAX) - 64) {
    payload->clear();
    return Status::Output("task " + std::to_string(index) +
                          ": its result exceeds 2 GB, the largest MPI message "
                          "this runner sends");
  }
  return status;
}

void Worker(std::size_t tasks, const MpiTask& work) {
  std::string bytes = EncodeResult(-1, Status::Ok(), "");
  while (true) {
    SendBytes(bytes, 0, kTagResult);
    std::string task;
    ReceiveBytes(0, kTagTask, &task);
    std::int64_t index = -1;
    if (task.size() == sizeof(index))
      std::memcpy(&index, task.data(), sizeof(index));
    if (index < 0 || static_cast<std::size_t>(index) >= tasks) return;
    std::string payload;
    const Status status =
        RunTask(work, static_cast<std::size_t>(index), &payload);
    bytes = EncodeResult(index, status, payload);
  }
}

}  // namespace

bool LaunchedByMpiLauncher() {
  for (const char* name :
       {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"}) {
    if (std::getenv(name) != nullptr) return true;
  }
  return false;
}

Status GetMpiWorld(MpiWorld* world) {
  *world = MpiWorld();
  if (!LaunchedByMpiLauncher()) return Status::Ok();
  return MpiSession::Get().Init(world);
}

Status RunMpiWorkQueue(std::size_t tasks, const MpiTask& work,
                       const MpiCollect& collect) {
  MpiWorld world;
  Status status = GetMpiWorld(&world);
  if (!status.ok()) return status;
  if (world.size == 1) {
    for (std::size_t i = 0; i < tasks; ++i) {
      std::string payload;
      const Status s = work(i, &payload);
      collect(i, s, &payload);
    }
    return Status::Ok();
  }
  if (!world.root()) {
    Worker(tasks, work);
    return Status::Ok();
  }
  // Rank 0: hand out tasks, compute some on a second thread, collect all.
  std::mutex mutex;
  std::size_t next = 0;
  std::deque<std::tuple<std::size_t, Status, std::string>> local_results;
  auto take = [&]() -> std::int64_t {
    std::lock_guard<std::mutex> lock(mutex);
    if (next >= tasks) return -1;
    return static_cast<std::int64_t>(next++);
  };
  std::thread local([&] {
    while (true) {
      const std::int64_t index = take();
      if (index < 0) return;
      std::string payload;
      Status s = work(static_cast<std::size_t>(index), &payload);
      std::lock_guard<std::mutex> lock(mutex);
      local_results.emplace_back(static_cast<std::size_t>(index), std::move(s),
                                 std::move(payload));
    }
  });
  std::size_t completed = 0;
  int active_workers = world.size - 1;
  while (completed < tasks || active_workers > 0) {
    bool busy = false;
    // Results of the local thread.
    while (true) {
      std::tuple<std::size_t, Status, std::string> result;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (local_results.empty()) break;
        result = std::move(local_results.front());
        local_results.pop_front();
      }
      collect(std::get<0>(result), std::get<1>(result), &std::get<2>(result));
      ++completed;
      busy = true;
    }
    // A message from a worker: its result (or readiness), then its next task.
    MPI_Status probe;
    int flag = 0;
    MPI_Iprobe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &flag, &probe);
    if (flag) {
      std::string bytes;
      const int source = ReceiveBytes(probe.MPI_SOURCE, kTagResult, &bytes);
      std::int64_t index = -1;
      Status task_status;
      std::string payload;
      if (!DecodeResult(bytes, &index, &task_status, &payload)) {
        status = Status::Invalid("MPI: a malformed result from rank " +
                                 std::to_string(source));
      } else if (index >= 0) {
        collect(static_cast<std::size_t>(index), task_status, &payload);
        ++completed;
      }
      const std::int64_t task = take();
      if (task < 0) --active_workers;
      SendBytes(std::string(reinterpret_cast<const char*>(&task), sizeof(task)),
                source, kTagTask);
      busy = true;
    }
    if (!busy) std::this_thread::sleep_for(kPollSleep);
  }
  local.join();
  return status;
}

Status GatherToRoot(const std::string& mine,
                    const std::function<Status(int, std::string*)>& on_root) {
  MpiWorld world;
  Status status = GetMpiWorld(&world);
  if (!status.ok()) return status;
  std::string text = mine;
  if (world.size == 1) return on_root(0, &text);
  if (!world.root()) {
    SendBytes(mine, 0, kTagGather);
    return Status::Ok();
  }
  status = on_root(0, &text);
  // Receive every rank's text even after a failure, so that no sender waits.
  for (int rank = 1; rank < world.size; ++rank) {
    ReceiveBytes(rank, kTagGather, &text);
    const Status s = on_root(rank, &text);
    if (status.ok()) status = s;
  }
  return status;
}

Status ShareFromRoot(const Status& status, std::string* payload) {
  MpiWorld world;
  const Status mpi = GetMpiWorld(&world);
  if (!mpi.ok()) return mpi;
  if (world.size == 1) return status;
  if (world.root()) {
    const std::string bytes = EncodeResult(0, status, *payload);
    for (int rank = 1; rank < world.size; ++rank) {
      SendBytes(bytes, rank, kTagShare);
    }
    return status;
  }
  std::string bytes;
  ReceiveBytes(0, kTagShare, &bytes);
  std::int64_t index = 0;
  Status shared;
  if (!DecodeResult(bytes, &index, &shared, payload)) {
    return Status::Invalid("MPI: a malformed message from rank 0");
  }
  return shared;
}

}  // namespace lostplot::cli
