#include "hcp/models/bf16_weights.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <mutex>
#include <unordered_map>

#include "hcp/models/conv1d_gemm.h"
#include "hcp/models/skinny_gemm.h"

namespace hcp::models {
namespace {

struct Entry {
  c10::weak_intrusive_ptr<c10::TensorImpl> owner{c10::intrusive_ptr<c10::TensorImpl>()};
  const void* data = nullptr;
  std::int64_t version = -1;
  at::Tensor copy;
};

struct Table {
  std::mutex mutex;
  std::unordered_map<const c10::TensorImpl*, Entry> entries;
};

Table& table() {
  static Table* t = new Table();  // never destroyed: copies may be asked for during exit
  return *t;
}

}  // namespace

at::Tensor bfloat16_copy(const at::Tensor& weight) {
  TORCH_CHECK(
      weight.device().is_cpu() && weight.scalar_type() == at::kFloat && weight.is_contiguous(),
      "bfloat16_copy: a contiguous float32 CPU weight expected");
  const std::int64_t version = static_cast<std::int64_t>(weight._version());
  Table& t = table();
  std::lock_guard<std::mutex> lock(t.mutex);
  const auto it = t.entries.find(weight.unsafeGetTensorImpl());
  if (it != t.entries.end() && !it->second.owner.expired() &&
      it->second.data == weight.data_ptr() && it->second.version == version) {
    return it->second.copy;
  }
  for (auto e = t.entries.begin(); e != t.entries.end();) {  // drop the copies of freed weights
    e = e->second.owner.expired() ? t.entries.erase(e) : std::next(e);
  }
  at::Tensor copy = at::empty(weight.sizes(), weight.options().dtype(at::kBFloat16));
  to_bfloat16(weight.data_ptr<float>(), reinterpret_cast<std::uint16_t*>(copy.data_ptr()),
              weight.numel());
  t.entries.insert_or_assign(
      weight.unsafeGetTensorImpl(),
      Entry{c10::weak_intrusive_ptr<c10::TensorImpl>(weight.getIntrusivePtr()), weight.data_ptr(),
            version, copy});
  return copy;
}

bool linear_bf16_applies(const at::Tensor& x) {
  return x.device().is_cpu() && x.scalar_type() == at::kFloat && x.dim() == 2 && x.size(0) >= 1 &&
         x.size(0) <= kSkinnyMaxColumns && skinny_gemm_available();
}

at::Tensor linear_bf16(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias) {
  TORCH_CHECK(linear_bf16_applies(x) && weight.dim() == 2 && weight.size(1) == x.size(1),
              "linear_bf16: x [B <= ", kSkinnyMaxColumns, ", in] float32 on the CPU expected");
  const at::Tensor xc = x.contiguous(), w = weight.contiguous(), b = bias.contiguous();
  const at::Tensor w16 = bfloat16_copy(w);
  const std::int64_t M = w.size(0), N = xc.size(0), K = xc.size(1);
  at::Tensor out = at::empty({M, N}, x.options());  // C [out, B] = W16 x^T
  const auto* A = reinterpret_cast<const std::uint16_t*>(w16.data_ptr());
  const float* Bt = xc.data_ptr<float>();
  const float* bias_ptr = b.defined() && b.numel() > 0 ? b.data_ptr<float>() : nullptr;
  float* C = out.data_ptr<float>();
  const std::int64_t grain =
      std::max<std::int64_t>(2, (std::int64_t{1} << 19) / std::max<std::int64_t>(K, 1));
  at::parallel_for(0, M, grain, [&](std::int64_t begin, std::int64_t end) {
    skinny_gemm_bf16(A, Bt, bias_ptr, C, M, N, K, begin, end);
  });
  return out.t().contiguous();
}

at::Tensor packed_product(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias,
                          WeightPrecision weights) {
  const bool autograd = at::GradMode::is_enabled() && (x.requires_grad() || weight.requires_grad());
  if (weights == WeightPrecision::bf16 && !autograd && linear_bf16_applies(x)) {
    return linear_bf16(x, weight, bias);
  }
  if (x.dim() == 2 && x.size(0) == 1) return at::addmv(bias, weight, x[0]).unsqueeze(0);
  return at::addmm(bias, x, weight.t());
}

std::int64_t bfloat16_copies() {
  Table& t = table();
  std::lock_guard<std::mutex> lock(t.mutex);
  return static_cast<std::int64_t>(t.entries.size());
}

}  // namespace hcp::models
