#include "hcp/data/d3il_demo.h"

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/data/pickle_reader.h"

namespace fs = std::filesystem;

namespace hcp::data {
namespace {

// [n, >=2] float array of robot[key], as doubles in C order, with its column count.
std::vector<double> position_array(const pickle::Value& robot, const std::string& key,
                                   const std::string& file, std::int64_t& rows,
                                   std::int64_t& cols) {
  const pickle::Value* value = robot.find(key);
  if (!value) throw Error(file + ": missing robot['" + key + "']");
  if (!value->is_array()) {
    throw Error(file + ": robot['" + key + "'] is a " + value->kind_name() + ", not an array");
  }
  const pickle::NdArray& array = value->as_array();
  if (array.dtype != pickle::DType::kFloat64 && array.dtype != pickle::DType::kFloat32) {
    throw Error(file + ": robot['" + key + "'] is " + array.describe() + ", expected float64");
  }
  if (array.shape.size() != 2 || array.shape[1] < 2 || array.shape[0] < 1) {
    throw Error(file + ": robot['" + key + "'] is " + array.describe() +
                ", expected a (n, 3) position array");
  }
  rows = array.shape[0];
  cols = array.shape[1];
  std::vector<double> data = array.to_double();
  for (std::int64_t i = 0; i < rows * cols; ++i) {
    if (!std::isfinite(data[static_cast<size_t>(i)])) {
      throw Error(file + ": robot['" + key + "'] has a NaN or Inf at row " +
                  std::to_string(i / cols));
    }
  }
  return data;
}

}  // namespace

D3ilDemo read_d3il_demo(const fs::path& file) {
  return d3il_demo_from_value(pickle::read_pickle_file(file.string()), file.filename().string());
}

D3ilDemo d3il_demo_from_value(const pickle::Value& root, const std::string& name) {
  if (!root.is_dict())
    throw Error(name + ": expected a dict at the top level, got " + root.kind_name());
  const pickle::Value* robot = root.find("robot");
  if (!robot || !robot->is_dict()) throw Error(name + ": missing the 'robot' dict");

  std::int64_t n = 0, des_cols = 0, c_rows = 0, c_cols = 0;
  const std::vector<double> des = position_array(*robot, "des_c_pos", name, n, des_cols);
  const std::vector<double> c = position_array(*robot, "c_pos", name, c_rows, c_cols);
  if (c_rows != n) {
    throw Error(name + ": des_c_pos has " + std::to_string(n) + " rows but c_pos has " +
                std::to_string(c_rows));
  }

  D3ilDemo demo;
  demo.source_file = name;
  demo.steps = n;
  demo.obs.resize(static_cast<size_t>(n * 4));
  demo.action.assign(static_cast<size_t>(n * 2), 0.0);
  for (std::int64_t t = 0; t < n; ++t) {
    for (int d = 0; d < 2; ++d) {
      demo.obs[static_cast<size_t>(t * 4 + d)] = des[static_cast<size_t>(t * des_cols + d)];
      demo.obs[static_cast<size_t>(t * 4 + 2 + d)] = c[static_cast<size_t>(t * c_cols + d)];
      if (t + 1 < n) {  // action[t] = des[t+1] - des[t]; the last action stays 0
        demo.action[static_cast<size_t>(t * 2 + d)] =
            des[static_cast<size_t>((t + 1) * des_cols + d)] -
            des[static_cast<size_t>(t * des_cols + d)];
      }
    }
  }
  return demo;
}

std::vector<fs::path> d3il_demo_files(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error("'" + dir.string() + "' is not a folder");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file() && entry.path().extension() == ".pkl")
      files.push_back(entry.path());
  }
  if (ec) throw Error("cannot list '" + dir.string() + "': " + ec.message());
  if (files.empty()) throw Error("'" + dir.string() + "' holds no .pkl demonstration files");
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  return files;
}

}  // namespace hcp::data
