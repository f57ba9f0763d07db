#include "envs/avoiding/avoiding_scene.h"

#include <cstring>
#include <mutex>
#include <sstream>

#include "envs/avoiding/avoiding_controller.h"
#include "envs/avoiding/avoiding_geometry.h"
#include "hcp/core/error.h"

namespace hcp::envs::avoiding {
namespace {

constexpr const char* kSceneFile = "avoiding.xml";

// mjVFS is ~2 MB of fixed arrays: on the heap, emptied on every path out.
struct VfsDeleter {
  void operator()(mjVFS* vfs) const {
    mj_deleteVFS(vfs);
    delete vfs;
  }
};

}  // namespace

std::string avoiding_mjcf(const AvoidingSettings& settings) {
  const ControllerGains gains = controller_gains(settings.controller);
  std::ostringstream x;
  x.precision(17);
  x << "<mujoco model=\"avoiding\">\n"
    << "  <option timestep=\"" << settings.timestep
    << "\" gravity=\"0 0 0\" integrator=\"Euler\"/>\n"
    << "  <worldbody>\n";
  for (const Cylinder& c : kCylinders) {
    x << "    <geom name=\"" << c.name << "\" type=\"cylinder\" pos=\"" << c.x << " " << c.y
      << " 0\" size=\"" << c.radius << " " << c.half_height << "\" rgba=\"1 0 0 1\"/>\n";
  }
  x << "    <body name=\"rod\" pos=\"0 0 0\">\n"
    << "      <joint name=\"x\" type=\"slide\" axis=\"1 0 0\" damping=\"" << gains.kd << "\"/>\n"
    << "      <joint name=\"y\" type=\"slide\" axis=\"0 1 0\" damping=\"" << gains.kd << "\"/>\n"
    << "      <geom name=\"rod\" type=\"cylinder\" pos=\"0 0 0.05\" size=\"" << kRodRadius
    << " 0.05\" mass=\"" << gains.mass << "\" rgba=\"0.2 0.2 0.2 1\"/>\n"
    << "    </body>\n"
    << "  </worldbody>\n"
    << "  <actuator>\n";
  for (const char* axis : {"x", "y"}) {
    x << "    <position name=\"a" << axis << "\" joint=\"" << axis << "\" kp=\"" << gains.kp << "\"";
    if (gains.force_limit > 0) {
      x << " forcelimited=\"true\" forcerange=\"" << -gains.force_limit << " "
        << gains.force_limit << "\"";
    }
    x << "/>\n";
  }
  x << "  </actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

MjModelPtr load_avoiding_model(const AvoidingSettings& settings) {
  const std::string xml = avoiding_mjcf(settings);
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), kSceneFile, static_cast<int>(xml.size())) != 0) {
    throw Error("MuJoCo: cannot create the in-memory scene file");
  }
  const int index = mj_findFileVFS(vfs.get(), kSceneFile);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());

  // MuJoCo's XML parser keeps global state in some versions: one compilation at a time.
  static std::mutex parser_mutex;
  char error[1000] = "";
  mjModel* model = nullptr;
  {
    std::lock_guard<std::mutex> lock(parser_mutex);
    model = mj_loadXML(kSceneFile, vfs.get(), error, sizeof(error));
  }
  if (!model) throw Error(std::string("MuJoCo: cannot compile the Avoiding scene: ") + error);
  return MjModelPtr(model);
}

MjDataPtr make_data(const mjModel& model) {
  mjData* data = mj_makeData(&model);
  if (!data) throw Error("MuJoCo: cannot allocate mjData for the Avoiding scene");
  return MjDataPtr(data);
}

}  // namespace hcp::envs::avoiding
