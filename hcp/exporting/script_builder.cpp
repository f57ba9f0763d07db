#include "hcp/exporting/script_builder.h"

#include <torch/csrc/jit/frontend/resolver.h>
#include <torch/csrc/jit/frontend/sugared_value.h>

#include <cstdio>

#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp::exporting {
namespace {

namespace jit = torch::jit;

// `torch.ops`: torch.ops.NS.op is the registered operator NS::op, as in Python (the archive's
// code is serialized as ops.NS.op, which torch.jit.load resolves the same way).
struct OpsValue : jit::SugaredValue {
  std::string kind() const override { return "torch.ops"; }
  std::shared_ptr<jit::SugaredValue> attr(const jit::SourceRange&, jit::GraphFunction&,
                                          const std::string& field) override {
    return std::make_shared<jit::BuiltinModule>(field);
  }
};

// `torch`: the aten operators, plus the dtypes the exported code names (the C++ front end's own
// resolver knows no dtypes; Python's serializer writes them as these integer constants).
struct TorchValue : jit::BuiltinModule {
  TorchValue() : BuiltinModule("aten") {}
  std::shared_ptr<jit::SugaredValue> attr(const jit::SourceRange& loc, jit::GraphFunction& m,
                                          const std::string& field) override {
    static const std::map<std::string, c10::ScalarType> dtypes{
        {"uint8", c10::kByte}, {"float32", c10::kFloat}, {"int64", c10::kLong}};
    const auto it = dtypes.find(field);
    if (it != dtypes.end()) {
      return std::make_shared<jit::SimpleValue>(m.graph()->insertConstant(it->second, loc));
    }
    if (field == "ops") return std::make_shared<OpsValue>();
    return BuiltinModule::attr(loc, m, field);
  }
};

struct ExportResolver : jit::Resolver {
  std::shared_ptr<jit::SugaredValue> resolveValue(const std::string& name, jit::GraphFunction&,
                                                  const jit::SourceRange&) override {
    if (name == "torch") return std::make_shared<TorchValue>();
    if (name == "RuntimeError") return std::make_shared<jit::ExceptionValue>("hcp policy");
    return nullptr;
  }
};

}  // namespace

// ---- TensorSource -----------------------------------------------------------------------------

TensorSource::TensorSource(const torch::nn::Module& module) {
  for (const auto& item : module.named_parameters(/*recurse=*/true)) {
    (*tensors_)[item.key()] = item.value().detach().contiguous();
  }
  for (const auto& item : module.named_buffers(/*recurse=*/true)) {
    (*tensors_)[item.key()] = item.value().detach().contiguous();
  }
}

at::Tensor TensorSource::take(const std::string& name) {
  const at::Tensor& tensor = peek(name);
  taken_->insert(prefix_ + name);
  return tensor;
}

const at::Tensor& TensorSource::peek(const std::string& name) const {
  const std::string full = prefix_ + name;
  const auto it = tensors_->find(full);
  HCP_CHECK(it != tensors_->end(), "export: the model has no tensor '" << full << "'");
  return it->second;
}

TensorSource TensorSource::under(const std::string& prefix) const {
  TensorSource view = *this;
  view.prefix_ = prefix_ + prefix;
  return view;
}

std::vector<std::string> TensorSource::untaken() const {
  std::vector<std::string> out;
  for (const auto& [name, tensor] : *tensors_) {
    if (!taken_->count(name)) out.push_back(name);
  }
  return out;
}

// ---- ScriptBuilder ----------------------------------------------------------------------------

const char* archive_kernels_name(ArchiveKernels kernels) {
  return kernels == ArchiveKernels::hcp_ops ? "hcp_ops" : "aten";
}

ScriptBuilder::ScriptBuilder(ArchiveKernels kernels, models::WeightPrecision weights)
    : kernels_(kernels), weights_(weights), unit_(std::make_shared<jit::CompilationUnit>()) {}

jit::Module ScriptBuilder::instance(const std::string& type) {
  const auto it = types_.find(type);
  if (it != types_.end()) return jit::Module(unit_, it->second);
  jit::Module m(c10::QualifiedName("__torch__.hcp." + type), unit_);
  types_[type] = m.type();
  return m;
}

void ScriptBuilder::define_once(jit::Module& m, const std::string& source) {
  const std::string name = m.type()->name()->qualifiedName();
  if (!defined_.insert(name).second) return;
  HCP_CHECK(kernels_ == ArchiveKernels::hcp_ops || source.find("torch.ops.") == std::string::npos,
            "export: " << name << " calls a custom operator in an aten-only archive");
  if (source.find("torch.ops.hcp.") != std::string::npos) uses_hcp_ops_ = true;
  try {
    m.define(source, std::make_shared<ExportResolver>());
  } catch (const std::exception& e) {
    throw Error("export: the TorchScript of " + name + " does not compile: " + e.what());
  }
}

// ---- helpers ----------------------------------------------------------------------------------

std::string identifier(const std::string& name) {
  std::string out;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    out += ok ? c : '_';
  }
  if (out.empty() || (out[0] >= '0' && out[0] <= '9')) out = "k_" + out;
  return out;
}

std::string string_literal(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string dims_text(const std::vector<std::int64_t>& values) {
  std::vector<std::string> parts;
  for (const auto v : values) parts.push_back(std::to_string(v));
  return join(parts, ", ");
}

std::string list_literal(const std::vector<std::int64_t>& values) {
  return "[" + dims_text(values) + "]";
}

void add_parameter(jit::Module& m, const std::string& name, const at::Tensor& tensor) {
  m.register_parameter(name, tensor, /*is_buffer=*/false);
}

void add_buffer(jit::Module& m, const std::string& name, const at::Tensor& tensor) {
  m.register_buffer(name, tensor);
}

void add_int(jit::Module& m, const std::string& name, std::int64_t value) {
  m.register_attribute(name, c10::IntType::get(), value);
}

void add_bool(jit::Module& m, const std::string& name, bool value) {
  m.register_attribute(name, c10::BoolType::get(), value);
}

void add_float(jit::Module& m, const std::string& name, double value) {
  m.register_attribute(name, c10::FloatType::get(), value);
}

void add_str(jit::Module& m, const std::string& name, const std::string& value) {
  m.register_attribute(name, c10::StringType::get(), value);
}

void add_int_list(jit::Module& m, const std::string& name, const std::vector<std::int64_t>& values) {
  m.register_attribute(name, c10::ListType::ofInts(), c10::List<std::int64_t>(values));
}

void add_float_list(jit::Module& m, const std::string& name, const std::vector<double>& values) {
  m.register_attribute(name, c10::ListType::ofFloats(), c10::List<double>(values));
}

void add_bool_list(jit::Module& m, const std::string& name, const std::vector<bool>& values) {
  c10::List<bool> list;
  for (const bool v : values) list.push_back(v);
  m.register_attribute(name, c10::ListType::create(c10::BoolType::get()), list);
}

}  // namespace hcp::exporting
