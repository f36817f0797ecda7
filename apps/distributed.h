// Campaigns and calibrations spread over processes: campaign shards
// (`campaign --shard I/N`), calibration statistics (`calibrate
// --stats-out`), and both under MPI (mpi_runner.h). The commands call these
// from a branch; the libraries do the work (sim/campaign_shard.h,
// calib/stats_inputs.h).
#pragma once

#include <string>
#include <vector>

#include "cli_common.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/sim/campaign.h"

namespace lostplot::cli {

// Whether the campaign or calibrate command must take the paths below: a
// shard or statistics output was asked for, or an MPI launcher started us.
bool UseDistributedPath(const std::string& shard_or_stats_out);

// Runs `campaign` (or its shard `shard`, "I/N", when not empty) into
// `output_dir`: on `jobs` threads in one process, or over the MPI ranks
// when launched by mpirun/srun (then rank 0 writes every file). Writes the
// same files as `campaign` in one process (a shard: its streams and
// index.shard-I-of-N.csv). A failed run is reported with its run id and
// file; the other runs still complete.
Status RunCampaignDistributed(const sim::CampaignConfig& campaign, int jobs,
                              const std::string& output_dir,
                              const std::string& shard);

// Builds the calibration statistics of `inputs` (calib/stats_inputs.h; over
// the MPI ranks when launched by mpirun/srun) and writes them to
// `stats_out`, byte-identical whatever the number of ranks. An unreadable
// input is reported with its name after every other input was read. The
// statistics carry an IMU block (calib/imu_stats.h, the IMU taken as
// measured imu_latency_s before its stamps) when an input has IMU columns.
Status RunCalibrationDistributed(const std::vector<std::string>& inputs,
                                 const InputOptions& input_options,
                                 const calib::CalibratorOptions& options,
                                 const std::string& stats_out,
                                 double imu_latency_s = 0.0);

// What ReadInputsOverMpi did.
struct MpiRead {
  // The inputs were read over MPI ranks (else: read them in this process).
  bool used = false;
  // This rank's part is done and it has nothing more to do (ranks > 0).
  bool done = false;
};

// For the exact calibration under mpirun/srun: the ranks read and hash
// `paths` (dynamic load balancing) and send rank 0 what the calibrator reads
// of each stream (source, times, velocities, labels, truth), so that rank 0
// calibrates exactly as one process would. Fills `streams` and `inputs`
// (sized to `paths`) on rank 0. Does nothing (read->used false) outside MPI
// or with one rank. Unreadable inputs are reported together, by name.
Status ReadInputsOverMpi(const std::vector<std::string>& paths,
                         const InputOptions& input_options,
                         std::vector<VelocityStream>* streams,
                         std::vector<calib::CalibrationInput>* inputs,
                         MpiRead* read);

}  // namespace lostplot::cli
