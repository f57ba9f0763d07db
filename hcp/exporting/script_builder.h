// Building TorchScript modules from the C++ frontend's trained modules (docs/export.md, "How it
// is built"). C++ frontend modules cannot be scripted, so each exported module is a
// torch::jit::Module whose tensors are registered from the eager module's parameters and whose
// methods are defined from TorchScript source. ScriptBuilder owns the compilation unit of one
// export:
//   - instance(type) gives a new object of a named class; the class is created on first use and
//     its methods are compiled once (define_once), after the first instance has its attributes,
//     so the teacher's and the student's networks share one set of classes;
//   - take(name) hands out the eager tensor `name` (a parameter or buffer of the source module)
//     and records it, so that an export can prove that every trained tensor went in.
// The resolver knows `torch` (aten operators, torch.ops.<namespace>.<op> for registered custom
// operators, and the dtypes torch.uint8 / float32 / int64) and `RuntimeError`, whose messages
// read "hcp policy: ...".
// The builder also carries the archive's kind (ArchiveKernels): which operators the generated
// code may call, and whether any code it compiled does call hcp's own (uses_hcp_ops).
#pragma once

#include <torch/script.h>

#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "hcp/models/conv_impl.h"

namespace hcp::exporting {

/// The named tensors of an eager module (parameters and buffers, recursive names).
class TensorSource {
 public:
  TensorSource() = default;
  explicit TensorSource(const torch::nn::Module& module);

  /// The tensor `prefix + name` (detached, contiguous); hcp::Error naming it when absent.
  at::Tensor take(const std::string& name);
  /// The same tensor without recording it as taken (to decide how to export it).
  const at::Tensor& peek(const std::string& name) const;
  /// A view of the names under `prefix` ("unet." gives "unet.down_modules...").
  TensorSource under(const std::string& prefix) const;
  /// Names never taken (for the check that an export is complete).
  std::vector<std::string> untaken() const;
  std::size_t size() const { return tensors_->size(); }

 private:
  std::shared_ptr<std::map<std::string, at::Tensor>> tensors_ =
      std::make_shared<std::map<std::string, at::Tensor>>();
  std::shared_ptr<std::set<std::string>> taken_ = std::make_shared<std::set<std::string>>();
  std::string prefix_;
};

/// The operators an archive runs (docs/export.md, "Archive kinds"). `hcp_ops`: the UNet's
/// convolutions and Mish call hcp's kernels as custom operators (models/torch_ops.h), as fast as
/// the eager policy, and the archive needs libhcp_ops.so where it is loaded. `aten`: aten's
/// operators only, for a runtime that has LibTorch and nothing else.
enum class ArchiveKernels { hcp_ops, aten };

/// "hcp_ops" | "aten", as metadata.json and `hcp export --kernels` spell them.
const char* archive_kernels_name(ArchiveKernels kernels);

class ScriptBuilder {
 public:
  /// `weights`: the precision hcp::conv1d streams the weights in (an hcp_ops archive only).
  explicit ScriptBuilder(ArchiveKernels kernels = ArchiveKernels::hcp_ops,
                         models::WeightPrecision weights = models::WeightPrecision::fp32);

  ArchiveKernels kernels() const { return kernels_; }
  models::WeightPrecision weights() const { return weights_; }
  /// Whether a compiled method calls torch.ops.hcp (the archive then needs libhcp_ops.so).
  bool uses_hcp_ops() const { return uses_hcp_ops_; }

  /// A new object of class `__torch__.hcp.<type>`.
  torch::jit::Module instance(const std::string& type);
  /// Compiles `source` as the methods of m's class unless that class already has them.
  void define_once(torch::jit::Module& m, const std::string& source);

  const std::shared_ptr<torch::jit::CompilationUnit>& unit() const { return unit_; }

 private:
  ArchiveKernels kernels_;
  models::WeightPrecision weights_;
  bool uses_hcp_ops_ = false;
  std::shared_ptr<torch::jit::CompilationUnit> unit_;
  std::map<std::string, c10::ClassTypePtr> types_;
  std::set<std::string> defined_;
};

/// A Python identifier for a key name ("agent_pos" stays, "cam-1" becomes "cam_1").
std::string identifier(const std::string& name);
/// A TorchScript string literal (double quotes, escaped).
std::string string_literal(const std::string& text);
/// "1, 2, 3" for an int list, and "[1, 2, 3]".
std::string dims_text(const std::vector<std::int64_t>& values);
std::string list_literal(const std::vector<std::int64_t>& values);

/// Registers `tensor` as a parameter (trained weights) or buffer of `m`.
void add_parameter(torch::jit::Module& m, const std::string& name, const at::Tensor& tensor);
void add_buffer(torch::jit::Module& m, const std::string& name, const at::Tensor& tensor);
void add_int(torch::jit::Module& m, const std::string& name, std::int64_t value);
void add_bool(torch::jit::Module& m, const std::string& name, bool value);
void add_float(torch::jit::Module& m, const std::string& name, double value);
void add_str(torch::jit::Module& m, const std::string& name, const std::string& value);
void add_int_list(torch::jit::Module& m, const std::string& name,
                  const std::vector<std::int64_t>& values);
void add_float_list(torch::jit::Module& m, const std::string& name,
                    const std::vector<double>& values);
void add_bool_list(torch::jit::Module& m, const std::string& name, const std::vector<bool>& values);

}  // namespace hcp::exporting
