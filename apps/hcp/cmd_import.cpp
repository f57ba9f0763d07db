// hcp import d3il DIR --out FILE.h5: real D3IL Avoiding demonstrations -> our HDF5 layout.
// hcp import zarr DIR.zarr --out FILE.h5: Diffusion Policy's ReplayBuffer (its Push-T demos) -> the
// same layout, with our Push-T env's observation keys.
#include <chrono>
#include <iostream>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/data/d3il_import.h"
#include "hcp/data/dp_zarr_import.h"

namespace hcp::cli {

void add_import_command(CLI::App& root, Commands& commands) {
  CLI::App* import = root.add_subcommand("import", "Convert external demonstrations to HDF5");
  import->require_subcommand(1);

  struct Args {
    std::string dir;
    std::string out;
  };
  auto args = std::make_shared<Args>();
  CLI::App* d3il = import->add_subcommand(
      "d3il", "D3IL Avoiding demonstrations (one pickle per demo) -> HDF5 (robomimic layout)");
  d3il->add_option("DIR", args->dir, "folder of D3IL *.pkl demonstrations")->required();
  d3il->add_option("--out", args->out, "output HDF5 file (written only if every demo decodes)")
      ->required();
  commands.push_back(
      {d3il, [args] {
         const auto start = std::chrono::steady_clock::now();
         const data::D3ilImportResult result = data::import_d3il_avoiding(args->dir, args->out);
         const double seconds =
             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
         std::cout << "imported " << result.episodes << " demonstrations, " << result.steps
                   << " steps -> " << args->out << " (" << seconds << " s)\n";
         return 0;
       }});

  struct ZarrArgs {
    std::string dir;
    std::string out;
    bool no_images = false;
  };
  auto zargs = std::make_shared<ZarrArgs>();
  CLI::App* zarr = import->add_subcommand(
      "zarr",
      "Diffusion Policy's ReplayBuffer zarr (Push-T demonstrations) -> HDF5 (robomimic "
      "layout, our Push-T observation keys)");
  zarr->add_option("DIR", zargs->dir, "the .zarr folder (a zarr v2 group with data/ and meta/)")
      ->required();
  zarr->add_option("--out", zargs->out, "output HDF5 file (written only if every array decodes)")
      ->required();
  zarr->add_flag("--no-images", zargs->no_images, "skip data/img: a low-dim file, far faster");
  commands.push_back(
      {zarr, [zargs] {
         const auto start = std::chrono::steady_clock::now();
         data::DpZarrImportOptions options;
         options.images = !zargs->no_images;
         const data::DpZarrImportResult result =
             data::import_dp_zarr(zargs->dir, zargs->out, options);
         const double seconds =
             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
         std::cout << "imported " << result.episodes << " demonstrations, " << result.steps
                   << " steps" << (result.images ? "" : ", no images") << " -> " << zargs->out
                   << " (" << seconds << " s)\n";
         return 0;
       }});
}

}  // namespace hcp::cli
