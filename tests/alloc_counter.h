// Counts heap allocations made through operator new in a test executable, to
// prove the real-time rule ("Push allocates nothing"). Link the test with
// lostplot_alloc_counter to replace the global operator new.
#pragma once

namespace lostplot::testing {

// Allocations made so far by any thread.
long AllocationCount();

}  // namespace lostplot::testing
