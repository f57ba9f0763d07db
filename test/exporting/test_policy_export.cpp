// The TorchScript export (hcp/exporting/): for every sampler of the family the loaded archive
// computes what the eager policy computes for the same observations and noise; every trained
// tensor is in it; uint8 camera frames work; bad input at call time names the key and the shape;
// metadata.json and config.json travel in the archive; the deployment example loads both archive
// kinds in a process whose only hcp code is libhcp_ops.so and reproduces the eager actions.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hcp/core/error.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/exporting/policy_export.h"
#include "hcp/exporting/scripted_policy.h"
#include "hcp/models/skinny_gemm.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/samplers/ddim.h"
#include "hcp/policy/samplers/hcp_chain.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"
#include "test/support/zip_bytes.h"

using namespace hcp;
namespace fs = std::filesystem;

namespace {

// Tiny networks, a student that differs from its teacher, a non-trivial normalizer.
struct ExportFixture {
  policy::SamplerModels models;
  data::Normalizer normalizer;
  policy::ObsBatch obs;

  // with_image: an rgb key [3, 24, 24] (center crop 20 x 20, 4 keypoints) beside "state" [3].
  // three_levels: a 3-level UNet; film: cond_predict_scale.
  // down_dims: replaces the UNet's widths when given.
  explicit ExportFixture(bool with_image, bool three_levels = true, bool film = true,
                         models::ConvImpl conv_impl = models::ConvImpl::automatic,
                         std::vector<std::int64_t> down_dims = {}) {
    const experiment::Experiment e =
        experiment::load_experiment_text(test::tiny_teacher_yaml("unused.h5"), "toy.yaml", {});
    models.policy = e.settings.policy;  // horizon 8, To 2, Ta 4, K = 20
    if (three_levels) models.policy.unet.down_dims = {16, 32, 64};
    if (!down_dims.empty()) models.policy.unet.down_dims = down_dims;
    models.policy.unet.cond_predict_scale = film;
    models.policy.unet.conv_impl = conv_impl;
    models.policy.encoder.crop_height = 20;
    models.policy.encoder.crop_width = 20;
    models.policy.encoder.num_keypoints = 4;
    policy::PolicyShape shape;
    shape.obs.push_back({"state", models::ObsKeyType::LowDim, {3}});
    if (with_image) shape.obs.push_back({"image", models::ObsKeyType::Rgb, {3, 24, 24}});
    shape.action_dim = 2;
    torch::manual_seed(5);
    models.teacher = policy::DiffusionModel(shape, models.policy);
    models.student = policy::ConsistencyModel(shape, models.policy);
    models.student->init_from_teacher(models.teacher);
    torch::NoGradGuard no_grad;
    for (auto& p : models.student->parameters()) p.add_(0.01 * torch::randn_like(p));
    normalizer = policy::identity_normalizer(shape);
    normalizer.set("state", data::FieldNormalizer{torch::rand({3}) + 0.5, torch::randn({3})});
    normalizer.set(data::Normalizer::kActionKey,
                   data::FieldNormalizer{torch::full({2}, 2.0f), torch::full({2}, 0.5f)});
    obs["state"] = torch::randn({3, 2, 3});
    if (with_image) obs["image"] = torch::rand({3, 2, 3, 24, 24});
  }
};

policy::SamplerSettings sampler(const std::string& type, std::int64_t steps = 0, std::int64_t prefix = 0) {
  policy::SamplerSettings s;
  s.type = type;
  s.num_inference_steps = steps;
  s.prefix_steps.steps = prefix;
  return s;
}

// The samplers of the family with the settings that take each code path.
std::vector<std::pair<std::string, policy::SamplerSettings>> all_samplers() {
  auto ddim_noisy = sampler("ddim", 5);
  ddim_noisy.sections.set("ddim", policy::DdimOptions{0.5});
  auto chain = sampler("hcp_chain", 10, 4);
  chain.sections.set("hcp_chain", policy::HcpChainOptions{{8, 3}, 0.6});
  auto relabelled = sampler("hcp", 0, 3);  // the relabel is a plan step: exported as one
  relabelled.relabel_to = 9;
  auto top_relabelled = sampler("consistency");
  top_relabelled.relabel_to = 9;
  return {{"ddpm K", sampler("ddpm")},
          {"ddpm N=10", sampler("ddpm", 10)},
          {"ddim eta 0", sampler("ddim", 5)},
          {"ddim eta 0.5", ddim_noisy},
          {"hcp", sampler("hcp", 0, 7)},
          {"hcp whole chain", sampler("hcp", 10, 10)},
          {"hcp_no_ts", sampler("hcp", 0, 0)},
          {"consistency", sampler("consistency")},
          {"hcp_chain", chain},
          {"hcp_ode", sampler("hcp_ode", 0, 7)},
          {"hcp_denoise", sampler("hcp_denoise", 0, 7)},
          {"hcp relabelled", relabelled},
          {"consistency relabelled", top_relabelled}};
}

double max_diff(const at::Tensor& a, const at::Tensor& b) { return (a - b).abs().max().item<double>(); }

exporting::ScriptedPolicy export_and_load(const policy::HybridPolicy& eager, const fs::path& file) {
  exporting::save_exported_policy(exporting::export_policy(eager, {"ckpt", "student", 3, "a: 1\n"}), file);
  return exporting::ScriptedPolicy::load(file);
}

}  // namespace

TEST_CASE("the exported archive equals the eager policy for every sampler", "[export]") {
  test::TempDir dir;
  const ExportFixture f(/*with_image=*/false);
  for (const auto& [name, s] : all_samplers()) {
    INFO(name);
    policy::HybridPolicy eager(f.models, f.normalizer, s);
    exporting::ScriptedPolicy loaded = export_and_load(eager, dir.path() / "policy.pt");
    at::Generator g1 = policy::make_generator(11), g2 = policy::make_generator(11);
    const policy::PolicyOutput a = eager.predict_action(f.obs, g1);
    const policy::PolicyOutput b = loaded.predict_action(f.obs, g2);
    REQUIRE(b.action.sizes() == std::vector<std::int64_t>{3, 4, 2});
    CHECK(max_diff(a.action_pred, b.action_pred) <= 1e-5);
    CHECK(b.nfe == a.nfe);
    CHECK(loaded.noise_draws() == eager.plan().noise_draws());
    // Different noise, different actions: the comparison above is not trivially true.
    at::Generator g3 = policy::make_generator(12);
    CHECK(max_diff(loaded.predict_action(f.obs, g3).action, b.action) > 1e-3);
    // Without noise the module draws its own: right shape, finite.
    const at::Tensor own = loaded.call(f.obs, at::Tensor());
    CHECK(own.sizes() == std::vector<std::int64_t>{3, 8, 2});
    CHECK(torch::isfinite(own).all().item<bool>());
  }
}

TEST_CASE("other UNet shapes export exactly too (two levels, no FiLM scale)", "[export]") {
  test::TempDir dir;
  for (const bool three : {false, true}) {
    const ExportFixture f(false, three, /*film=*/!three);
    INFO("three levels " << three);
    policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 0, 5));
    exporting::ScriptedPolicy loaded = export_and_load(eager, dir.path() / "policy.pt");
    at::Generator g1 = policy::make_generator(3), g2 = policy::make_generator(3);
    CHECK(max_diff(eager.predict_action(f.obs, g1).action, loaded.predict_action(f.obs, g2).action) <= 1e-5);
  }
}

TEST_CASE("every conv_impl exports to an archive with the eager actions", "[export][conv1d_gemm]") {
  test::TempDir dir;
  using exporting::ArchiveKernels;
  for (const ArchiveKernels kernels : {ArchiveKernels::hcp_ops, ArchiveKernels::aten}) {
    for (const models::ConvImpl impl :
         {models::ConvImpl::aten, models::ConvImpl::gemm, models::ConvImpl::automatic}) {
      const ExportFixture f(false, true, true, impl);
      INFO("kernels " << exporting::archive_kernels_name(kernels) << ", conv_impl "
                      << enum_name(impl));
      policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 0, 5));
      const exporting::ExportedPolicy exported = exporting::export_policy(eager, {}, kernels);
      // hcp's operators exactly where the eager UNet runs hcp's kernels.
      const bool ops = kernels == ArchiveKernels::hcp_ops && impl != models::ConvImpl::aten;
      CHECK(exported.kernels == (ops ? ArchiveKernels::hcp_ops : ArchiveKernels::aten));
      CHECK(nlohmann::json::parse(exported.metadata_json)["kernels"] == (ops ? "hcp_ops" : "aten"));
      exporting::save_exported_policy(exported, dir.path() / "policy.pt");
      exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(dir.path() / "policy.pt");
      for (const std::int64_t batch : {1, 3}) {  // the skinny kernel at batch 1, BLAS or aten at 3
        INFO("batch " << batch);
        const policy::ObsBatch obs{{"state", f.obs.at("state").narrow(0, 0, batch)}};
        at::Generator g1 = policy::make_generator(3), g2 = policy::make_generator(3);
        const double diff =
            max_diff(eager.predict_action(obs, g1).action, loaded.predict_action(obs, g2).action);
        CHECK(diff <= 1e-5);
        // The same kernels in the same order: the hcp_ops archive computes the eager actions
        // bit for bit.
        if (ops) CHECK(diff == 0.0);
      }
    }
  }
}

TEST_CASE("a bf16 archive computes the bf16 eager actions; an aten archive cannot be bf16",
          "[export][bf16]") {
  test::TempDir dir;
  const ExportFixture f(false, true, true, models::ConvImpl::automatic, {64, 128});
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 0, 3));
  const exporting::ExportedPolicy exported = exporting::export_policy(
      eager, {}, exporting::ArchiveKernels::hcp_ops, models::WeightPrecision::bf16);
  CHECK(nlohmann::json::parse(exported.metadata_json)["weights"] == "bf16");
  exporting::save_exported_policy(exported, dir.path() / "bf16.pt");
  exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(dir.path() / "bf16.pt");
  // The actions of an untrained net saturate at the clip: compare the teacher's eps, at batch 1.
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({1, 8, 2}), t = torch::full({1}, 7.0);
  const torch::Tensor cond = torch::randn({1, f.models.teacher->unet->global_cond_dim()});
  policy::DiffusionModel teacher = f.models.teacher;
  const torch::Tensor fp32 = teacher->predict_eps(x, t, cond);
  policy::set_weight_precision(f.models, models::WeightPrecision::bf16);
  const torch::Tensor bf16 = teacher->predict_eps(x, t, cond);
  policy::set_weight_precision(f.models, models::WeightPrecision::fp32);
  const torch::Tensor archived =
      loaded.module().attr("teacher").toModule().get_method("predict_eps")({x, t, cond}).toTensor();
  CHECK(max_diff(archived, bf16) == 0.0);  // the eager bf16 kernels, bit for bit
  if (models::skinny_gemm_available()) CHECK(max_diff(archived, fp32) > 0.0);
  CHECK_THROWS_WITH(exporting::export_policy(eager, {}, exporting::ArchiveKernels::aten,
                                             models::WeightPrecision::bf16),
                    Catch::Contains("weights bf16 needs an hcp_ops archive"));
}

TEST_CASE("an hcp_ops archive calls hcp::conv1d and hcp::mish; metadata names the library",
          "[export]") {
  const ExportFixture f(false);
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 0, 3));
  const exporting::ExportedPolicy fast = exporting::export_policy(eager, {});
  const exporting::ExportedPolicy plain =
      exporting::export_policy(eager, {}, exporting::ArchiveKernels::aten);
  auto unet_graph = [](const exporting::ExportedPolicy& e) {
    torch::jit::Module unet = e.module.attr("teacher").toModule().attr("unet").toModule();
    std::ostringstream text;
    text << *unet.get_method("forward").graph();
    for (const auto& child : unet.named_modules()) {
      for (const auto& method : child.value.get_methods()) text << *method.graph();
    }
    return text.str();
  };
  const std::string fast_graph = unet_graph(fast), plain_graph = unet_graph(plain);
  CHECK_THAT(fast_graph, Catch::Contains("hcp::conv1d") && Catch::Contains("hcp::mish"));
  CHECK_THAT(fast_graph, !Catch::Contains("aten::mish") && !Catch::Contains("aten::conv1d"));
  CHECK_THAT(plain_graph, !Catch::Contains("hcp::"));
  CHECK_THAT(plain_graph, Catch::Contains("aten::conv1d") && Catch::Contains("aten::mish"));
  // Both pack the FiLM Linears into one product (a gemv at batch 1), as the eager UNet does:
  // hcp::linear, or aten's addmv / addmm.
  CHECK_THAT(fast_graph, Catch::Contains("hcp::linear"));
  CHECK_THAT(plain_graph, Catch::Contains("aten::addmv"));
  const auto meta = nlohmann::json::parse(fast.metadata_json);
  CHECK(meta["kernels"] == "hcp_ops");
  CHECK(meta["kernel_library"] == "libhcp_ops.so");
  CHECK_FALSE(nlohmann::json::parse(plain.metadata_json).contains("kernel_library"));
  // A kind this hcp cannot serve is one clear line; an archive from before the key is aten's.
  using exporting::archive_kernels_of;
  CHECK(archive_kernels_of(R"({"format": "hcp-policy"})", "p.pt") ==
        exporting::ArchiveKernels::aten);
  CHECK_THROWS_WITH(archive_kernels_of(R"({"kernels": "hcp_ops_v9"})", "p.pt"),
                    "p.pt: the archive's kernels are 'hcp_ops_v9', which this hcp cannot serve (it "
                    "runs hcp_ops and aten archives)");
}

TEST_CASE(
    "an aten archive of auto exports the BLAS path of its large layers, conv1d at many columns",
    "[export][conv1d_gemm]") {
  test::TempDir dir;
  // 640 x 640 x 3 = 1.2 M weights per conv at level 1 (T = 4): the BLAS path up to 32 columns,
  // that is B <= 8.
  ExportFixture f(false, false, true, models::ConvImpl::automatic, {16, 640});
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 0, 3));
  const exporting::ExportedPolicy exported =
      exporting::export_policy(eager, {}, exporting::ArchiveKernels::aten);
  const torch::jit::Module mid =
      exported.module.attr("teacher").toModule().attr("unet").toModule().attr("mid0").toModule();
  CHECK(mid.attr("block0").toModule().attr("gemm_columns").toInt() == 32);
  const torch::jit::Module small = exported.module.attr("teacher")
                                       .toModule()
                                       .attr("unet")
                                       .toModule()
                                       .attr("down0_res0")
                                       .toModule();
  CHECK_FALSE(small.attr("block0").toModule().hasattr("gemm_columns"));  // a plain conv1d block
  exporting::save_exported_policy(exported, dir.path() / "auto.pt");
  exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(dir.path() / "auto.pt");
  for (const std::int64_t batch : {1, 8, 9}) {  // 4, 32 and 36 columns at level 1
    INFO("batch " << batch);
    const policy::ObsBatch obs{{"state", torch::randn({batch, 2, 3})}};
    at::Generator g1 = policy::make_generator(6), g2 = policy::make_generator(6);
    CHECK(max_diff(eager.predict_action(obs, g1).action, loaded.predict_action(obs, g2).action) <=
          1e-5);
  }
}

TEST_CASE("an image policy exports its ResNet encoders, and uint8 HWC frames work", "[export]") {
  test::TempDir dir;
  const ExportFixture f(/*with_image=*/true);
  auto chain = sampler("hcp_chain", 10, 4);
  chain.sections.set("hcp_chain", policy::HcpChainOptions{{5}});
  for (const auto& s : {sampler("ddpm", 5), sampler("hcp", 10, 3), chain}) {
    INFO(s.type);
    policy::HybridPolicy eager(f.models, f.normalizer, s);
    const exporting::ExportedPolicy exported = exporting::export_policy(eager, {});
    // Every trained tensor of both networks is in the module, and nothing else is.
    std::size_t eager_tensors = f.models.teacher->parameters().size() + f.models.teacher->buffers().size();
    if (eager.nfe().student > 0) {
      eager_tensors += f.models.student->parameters().size() + f.models.student->buffers().size();
    }
    CHECK(exported.tensors == eager_tensors);
    exporting::save_exported_policy(exported, dir.path() / "image.pt");
    exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(dir.path() / "image.pt");
    at::Generator g1 = policy::make_generator(4), g2 = policy::make_generator(4);
    const at::Tensor a = eager.predict_action(f.obs, g1).action;
    CHECK(max_diff(a, loaded.predict_action(f.obs, g2).action) <= 1e-5);

    // The same frames as a camera gives them: uint8 [B, To, H, W, C].
    const at::Tensor bytes = (f.obs.at("image") * 255.0).round().to(torch::kUInt8);
    policy::ObsBatch as_float = f.obs, as_uint8 = f.obs;
    as_float["image"] = bytes.to(torch::kFloat32) / 255.0;
    as_uint8["image"] = bytes.permute({0, 1, 3, 4, 2}).contiguous();
    at::Generator g3 = policy::make_generator(4), g4 = policy::make_generator(4);
    CHECK(max_diff(eager.predict_action(as_float, g3).action, loaded.predict_action(as_uint8, g4).action) <= 1e-5);
  }
}

TEST_CASE("bad input at call time names the key and the expected shape", "[export]") {
  test::TempDir dir;
  const ExportFixture f(/*with_image=*/true, false);
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 10, 2));
  exporting::ScriptedPolicy loaded = export_and_load(eager, dir.path() / "policy.pt");
  auto fails_with = [&](const policy::ObsBatch& obs, const at::Tensor& noise, const std::string& text) {
    try {
      loaded.call(obs, noise);
      FAIL("no error for: " << text);
    } catch (const Error& e) {
      INFO(e.what());
      CHECK_THAT(e.what(), Catch::Contains(text));
      CHECK(std::string(e.what()).find('\n') == std::string::npos);  // one line, no traceback
    }
  };
  policy::ObsBatch missing = f.obs;
  missing.erase("state");
  fails_with(missing, {}, "observation key 'state' is missing (expected float [B, 2, 3])");
  policy::ObsBatch wide = f.obs;
  wide["state"] = torch::zeros({3, 2, 4});
  fails_with(wide, {}, "observation 'state' has shape [3, 2, 4], expected float [B, 2, 3]");
  policy::ObsBatch short_history = f.obs;
  short_history["image"] = torch::zeros({3, 1, 3, 24, 24});
  fails_with(short_history, {}, "observation 'image' has shape [3, 1, 3, 24, 24], expected float "
                                "[B, 2, 3, 24, 24] in [0, 1] or uint8 [B, 2, 24, 24, 3]");
  policy::ObsBatch batches = f.obs;
  batches["state"] = torch::zeros({2, 2, 3});
  fails_with(batches, {}, "observation 'image' has batch size 3 but the keys before it have 2");
  policy::ObsBatch integers = f.obs;
  integers["state"] = torch::zeros({3, 2, 3}, torch::kInt64);
  fails_with(integers, {}, "observation 'state' must be a float tensor");
  fails_with(f.obs, torch::zeros({4, 3, 8, 2}),
             "noise has shape [4, 3, 8, 2], expected [3, 3, 8, 2] (draws, B, T, Da)");
}

TEST_CASE("a NaN or Inf observation is refused with its key and index, eager and archive alike",
          "[export]") {
  test::TempDir dir;
  const ExportFixture f(/*with_image=*/false, false);
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 10, 2));
  exporting::ScriptedPolicy loaded = export_and_load(eager, dir.path() / "policy.pt");
  const std::string nan_text =
      "observation 'state' has a NaN or Inf value at [1, 0, 2] (runtime.allow_nonfinite_obs=true "
      "passes it to the networks)";
  policy::ObsBatch nan = f.obs, inf = f.obs;
  nan["state"] = f.obs.at("state").clone();
  inf["state"] = f.obs.at("state").clone();
  nan["state"][1][0][2] = std::numeric_limits<float>::quiet_NaN();
  inf["state"][2][1][0] = -std::numeric_limits<float>::infinity();
  at::Generator g = policy::make_generator(1);
  CHECK_THROWS_WITH(eager.predict_action(nan, g), nan_text);
  CHECK_THROWS_WITH(loaded.predict_action(nan, g),
                    Catch::EndsWith(nan_text));  // after 'hcp policy: '
  CHECK_THROWS_WITH(eager.predict_action(inf, g),
                    Catch::Contains("'state' has a NaN or Inf value at [2, 1, 0]"));
  CHECK_THROWS_WITH(loaded.predict_action(inf, g),
                    Catch::Contains("'state' has a NaN or Inf value at [2, 1, 0]"));
  CHECK(nlohmann::json::parse(loaded.metadata_json())["allow_nonfinite_obs"] == false);

  SECTION("allowed, the value reaches the networks and the actions are NaN, as before the check") {
    eager.set_allow_nonfinite_obs(true);
    exporting::ScriptedPolicy allowing = export_and_load(eager, dir.path() / "allowing.pt");
    CHECK(nlohmann::json::parse(allowing.metadata_json())["allow_nonfinite_obs"] == true);
    at::Generator g1 = policy::make_generator(2), g2 = policy::make_generator(2);
    const at::Tensor a = eager.predict_action(nan, g1).action;
    const at::Tensor b = allowing.predict_action(nan, g2).action;
    CHECK(a.isnan().any().item<bool>());
    CHECK(b.isnan().any().item<bool>());
    // finite observations are unaffected by the flag
    at::Generator g3 = policy::make_generator(3), g4 = policy::make_generator(3);
    CHECK(max_diff(allowing.predict_action(f.obs, g3).action,
                   loaded.predict_action(f.obs, g4).action) <= 1e-5);
  }
}

TEST_CASE("the archive carries metadata.json and config.json and is written atomically", "[export]") {
  test::TempDir dir;
  const ExportFixture f(/*with_image=*/true, false);
  auto chain = sampler("hcp_chain", 10, 4);
  chain.sections.set("hcp_chain", policy::HcpChainOptions{{5}});
  policy::HybridPolicy eager(f.models, f.normalizer, chain);
  const fs::path file = dir.path() / "policy.pt";
  exporting::save_exported_policy(
      exporting::export_policy(eager, {"/x/student.ckpt", "student", 12, "name: toy\npolicy: {horizon: 8}\n"}),
      file);
  torch::jit::ExtraFilesMap extra{{"metadata.json", ""}, {"config.json", ""}};
  torch::jit::Module m = torch::jit::load(file.string(), c10::kCPU, extra);
  const auto meta = nlohmann::json::parse(extra["metadata.json"]);
  CHECK(meta["format"] == "hcp-policy");
  CHECK(meta["n_obs_steps"] == 2);
  CHECK(meta["n_action_steps"] == 4);
  CHECK(meta["horizon"] == 8);
  CHECK(meta["action_dim"] == 2);
  REQUIRE(meta["obs"].size() == 2);
  CHECK(meta["obs"][0]["name"] == "state");
  CHECK(meta["obs"][0]["shape"] == std::vector<int>{3});
  CHECK(meta["obs"][1]["type"] == "rgb");
  CHECK(meta["obs"][1]["input_shape"] == std::vector<int>{-1, 2, 3, 24, 24});
  CHECK(meta["sampler"]["type"] == "hcp_chain");
  CHECK(meta["sampler"]["teacher_steps"] == 4);
  CHECK(meta["sampler"]["chain_times"] == std::vector<int>{5});
  CHECK(meta["sampler"]["gamma"] == 1.0);  // the type's own keys
  CHECK_FALSE(meta["sampler"].contains("eta"));
  CHECK(meta["nfe"]["total"] == 6);
  CHECK(meta["noise_shape"] == std::vector<int>{6, -1, 8, 2});
  CHECK(meta["source"]["checkpoint"] == "/x/student.ckpt");
  CHECK(meta["source"]["step"] == 12);
  const auto config = nlohmann::json::parse(extra["config.json"]);
  CHECK(config["name"] == "toy");
  CHECK(config["policy"]["horizon"] == 8);
  // The module's own description of its inputs.
  const auto shapes = m.run_method("obs_shapes").toGenericDict();
  CHECK(shapes.at("image").toIntVector() == std::vector<std::int64_t>{2, 3, 24, 24});
  CHECK(m.attr("image_keys").toListRef().size() == 1);
  CHECK(m.attr("nfe").toInt() == 6);
  CHECK(m.find_method("predict_action"));
  CHECK(m.attr("teacher").toModule().find_method("predict_eps"));
  CHECK(m.attr("student").toModule().find_method("jump_from_vp"));
  CHECK(m.attr("normalizer").toModule().find_method("normalize_obs"));

  // Atomic: a write that fails (the target is a folder) leaves no temporary file behind.
  fs::create_directories(dir.path() / "taken.pt");
  CHECK_THROWS(exporting::save_exported_policy(exporting::export_policy(eager, {}), dir.path() / "taken.pt"));
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) files += entry.is_regular_file();
  CHECK(files == 1);  // policy.pt
  const fs::path junk = dir.write("junk.pt", "not a zip");
  CHECK_THROWS_WITH(exporting::ScriptedPolicy::load(junk), Catch::Contains("junk.pt: not a TorchScript archive"));
  // A valid zip with a damaged tensor: torch::jit::load would take it, the CRC-32 check does not.
  const std::string archive = test::read_text(dir.path() / "policy.pt");
  const std::size_t inside = test::middle_of_largest_record(archive, "/data/");
  REQUIRE(inside != std::string::npos);
  const auto damaged = dir.write("damaged.pt", test::flipped(archive, inside));
  CHECK_THROWS_WITH(
      exporting::ScriptedPolicy::load(damaged),
      Catch::StartsWith(damaged.string() + ": record '") && Catch::Contains("is corrupt"));
  CHECK_THROWS_WITH(exporting::ScriptedPolicy::load(dir.path() / "gone.pt"), Catch::Contains("gone.pt: no such file"));
  torch::jit::Module other("__torch__.Other");
  other.define("def forward(self, x: Tensor) -> Tensor:\n    return x\n");
  other.save((dir.path() / "other.pt").string());
  CHECK_THROWS_WITH(exporting::ScriptedPolicy::load(dir.path() / "other.pt"),
                    Catch::Contains("other.pt: not an hcp policy archive"));
}

// The deployment example's observation at control step k: 0.1 * (k + 1) everywhere, the history
// padded at the start with the first observation (examples/deploy_policy/deploy_policy.cpp).
TEST_CASE("the deployment example (LibTorch + libhcp_ops) reproduces the eager actions",
          "[export][deploy]") {
  test::TempDir dir;
  const ExportFixture f(/*with_image=*/false);
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 0, 6));
  const auto kernels =
      GENERATE(exporting::ArchiveKernels::hcp_ops, exporting::ArchiveKernels::aten);
  INFO("kernels " << exporting::archive_kernels_name(kernels));
  const fs::path file = dir.path() / "policy.pt";
  exporting::save_exported_policy(exporting::export_policy(eager, {}, kernels), file);

  const std::string binary = HCP_DEPLOY_POLICY_PATH;
  const auto r = test::run_process("'" + binary + "' '" + file.string() + "' --steps 2 --seed 5", dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("sampler hcp, NFE 7, To 2, Ta 4, Da 2"));
  // Parse "  a[i] = x y" lines: 2 steps x Ta rows.
  std::vector<double> printed;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("  a[", 0) != 0) continue;
    std::istringstream values(line.substr(line.find('=') + 1));
    for (double v; values >> v;) printed.push_back(v);
  }
  REQUIRE(printed.size() == 2 * 4 * 2);
  at::Generator g = policy::make_generator(5);
  for (int k = 0; k < 2; ++k) {
    const at::Tensor first = torch::full({1, 1, 3}, 0.1);
    const at::Tensor last = torch::full({1, 1, 3}, 0.1 * (k + 1));
    const at::Tensor a = eager.predict_action({{"state", torch::cat({first, last}, 1)}}, g).action;
    const at::Tensor b = torch::tensor(std::vector<double>(printed.begin() + k * 8, printed.begin() + k * 8 + 8))
                             .reshape({1, 4, 2});
    CHECK(max_diff(a.to(torch::kFloat64), b) <= 1e-5);
  }
  // A process without hcp code: the example's binary defines no hcp symbol.
  const auto nm = test::run_process("nm -C '" + binary + "'", dir.path());
  REQUIRE(nm.exit_code == 0);
  CHECK(nm.out.find("hcp::") == std::string::npos);
  // A broken archive: one clear line and a non-zero exit.
  const fs::path junk = dir.write("junk.pt", "not a zip");
  const auto bad = test::run_process("'" + binary + "' '" + junk.string() + "'", dir.path());
  CHECK(bad.exit_code == 1);
  CHECK_THAT(bad.err, Catch::StartsWith("deploy_policy: cannot load"));
}

// Writes the archives and the values they must reproduce for test/python/check_export.py (run by
// the ctest entry python_torch_jit_load, which skips when python3 cannot import torch).
TEST_CASE("python fixture", "[.python_fixture]") {
  const char* out = std::getenv("HCP_PYTHON_FIXTURE_DIR");
  REQUIRE(out != nullptr);
  const ExportFixture f(/*with_image=*/true, false);
  policy::HybridPolicy eager(f.models, f.normalizer, sampler("hcp", 10, 4));
  // Both archive kinds: policy.pt runs hcp's operators (libhcp_ops.so), policy_aten.pt aten's.
  exporting::save_exported_policy(exporting::export_policy(eager, {}), fs::path(out) / "policy.pt");
  exporting::save_exported_policy(
      exporting::export_policy(eager, {}, exporting::ArchiveKernels::aten),
      fs::path(out) / "policy_aten.pt");
  exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(fs::path(out) / "policy.pt");
  at::Generator g = policy::make_generator(9);
  std::vector<at::Tensor> draws;
  for (std::int64_t i = 0; i < loaded.noise_draws(); ++i) draws.push_back(policy::cpu_randn({3, 8, 2}, g, c10::kCPU));
  const at::Tensor noise = torch::stack(draws);
  at::Generator g_eager = policy::make_generator(9);
  const at::Tensor expected = eager.predict_action(f.obs, g_eager).action;
  auto values = [](const at::Tensor& t) {
    const at::Tensor c = t.to(torch::kFloat64).contiguous();
    return nlohmann::json{{"shape", c.sizes().vec()},
                          {"values", std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel())}};
  };
  nlohmann::json j;
  for (const auto& [key, x] : f.obs) j["obs"][key] = values(x);
  j["noise"] = values(noise);
  j["expected_action"] = values(expected);
  std::ofstream(fs::path(out) / "fixture.json") << j.dump();
}
