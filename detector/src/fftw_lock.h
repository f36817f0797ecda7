// FFTW's planner is not thread-safe: every plan is made and destroyed under
// this one lock. Executing a plan on new arrays (fftw_execute_dft*) is
// thread-safe and needs no lock.
#pragma once

#include <mutex>

namespace lostplot {

std::mutex& FftwPlannerMutex();

}  // namespace lostplot
