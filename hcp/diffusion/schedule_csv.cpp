#include "hcp/diffusion/schedule_csv.h"

#include <cstdio>

#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"

namespace hcp::diffusion {

std::string schedule_csv(const DdpmScheduler& scheduler) {
  // Only the plain-double tables are read: no tensor is touched here.
  const BetaSchedule& tables = scheduler.tables();
  std::string csv = "t,beta,alphas_cumprod,alpha,sigma\n";
  char row[160];
  for (size_t t = 0; t < tables.betas.size(); ++t) {
    const double ac = tables.alphas_cumprod[t];
    std::snprintf(row, sizeof(row), "%zu,%.17g,%.17g,%.17g,%.17g\n", t, tables.betas[t], ac,
                  alpha_from_alphas_cumprod(ac), sigma_from_alphas_cumprod(ac));
    csv += row;
  }
  return csv;
}

}  // namespace hcp::diffusion
