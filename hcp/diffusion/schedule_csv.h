// The table behind `hcp info schedule FILE.yaml`: the teacher's schedule and its sigma alignment.
#pragma once

#include <string>

namespace hcp::diffusion {

class DdpmScheduler;

/// CSV with header `t,beta,alphas_cumprod,alpha,sigma` and one row per t = 0..K-1; alpha and
/// sigma as Eqs. 3-4 (SigmaSchedule). Numbers with 17 significant digits (%.17g), which round-trip
/// float64 exactly. Lines end in '\n', the last one included.
std::string schedule_csv(const DdpmScheduler& scheduler);

}  // namespace hcp::diffusion
