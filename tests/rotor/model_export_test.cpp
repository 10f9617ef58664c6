// amb-design model: the .mat files round-trip through scipy.io.loadmat (/usr/bin/python3) with the
// documented variables and shapes, and the report carries the numbers it promises.
#include "core/rotor/model_export.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/numerics/mat_file.hpp"
#include "core/rotor/rotor_models.hpp"

namespace amb::rotor {
namespace {

TEST(ModelExportTest, WritesMatFilesThatScipyReads) {
  const std::string dir = (std::filesystem::temp_directory_path() / "amb_rotor_model_export_test").string();
  std::filesystem::remove_all(dir);
  const std::string report = export_design_models("configs/rigs/rotor.toml", dir);
  std::printf("%s", report.c_str());
  EXPECT_NE(report.find("full model (3.10) 92"), std::string::npos);
  EXPECT_NE(report.find("design model (3.12) 36"), std::string::npos);
  EXPECT_NE(report.find("(4 unstable)"), std::string::npos);
  EXPECT_NE(report.find("-30.00 dB at 4000 Hz"), std::string::npos);
  EXPECT_NE(report.find("phase at 1 kHz -23.00 deg"), std::string::npos);

  // Our own reader agrees with what was written.
  const numerics::StateSpace full = numerics::load_state_space(dir + "/full.mat");
  EXPECT_EQ(full.states(), 92);
  const RotorModels m = build_rotor_models(load_rotor_rig("configs/rigs/rotor.toml"));
  EXPECT_LT((full.A - full_model(m, 0.0).A).norm(), 1e-12 * full.A.norm());

  const std::string script =
      "import scipy.io as sio, numpy as np, sys\n"
      "d='" +
      dir +
      "'\n"
      "def chk(c, msg):\n"
      "    if not c: print('FAIL', msg); sys.exit(1)\n"
      "for f, n in [('full', 92), ('design', 36), ('gain_delay', 16), ('amplifier', 16), ('sensor', 32)]:\n"
      "    v = sio.loadmat(d + '/' + f + '.mat')\n"
      "    chk(v['A'].shape == (n, n), f + ' A shape ' + str(v['A'].shape))\n"
      "    chk(v['B'].shape[0] == n and v['C'].shape[1] == n, f + ' B/C')\n"
      "    chk(v['D'].shape == (v['C'].shape[0], v['B'].shape[1]), f + ' D')\n"
      "    chk(v['state_names'].size == n, f + ' state_names')\n"
      "    chk(v['input_names'].size == v['B'].shape[1], f + ' input_names')\n"
      "    chk(v['output_names'].size == v['C'].shape[0], f + ' output_names')\n"
      "v = sio.loadmat(d + '/full.mat')\n"
      "chk([str(x[0]) for x in v['input_names'].ravel()] == ['NDEX','NDEY','DEX','DEY'], 'channel names')\n"
      "chk(v['Bw'].shape == (92, 4), 'Bw')\n"
      "chk(int(np.sum(np.linalg.eigvals(v['A']).real > 0)) == 4, 'unstable poles')\n"
      "r = sio.loadmat(d + '/rotor_fe.mat')\n"
      "M, K, D, G = r['M'], r['K'], r['D'], r['G']\n"
      "chk(M.shape == (200, 200), 'M shape')\n"
      "chk(np.allclose(M, M.T) and np.allclose(K, K.T) and np.allclose(D, D.T), 'symmetry')\n"
      "chk(np.allclose(G, -G.T) and np.abs(G).max() > 0, 'skew G')\n"
      "chk(np.linalg.eigvalsh(M).min() > 0, 'M pd')\n"
      "z = r['node_position_m'].ravel()\n"
      "chk(z.size == 50 and abs(z[-1] - 1.23) < 1e-9, 'nodes')\n"
      "bx = r['bearing_dof_x'].ravel().astype(int); by = r['bearing_dof_y'].ravel().astype(int)\n"
      "chk(bx.size == 2 and np.all(by == bx + 1), 'bearing dofs')\n"
      "chk(abs(z[(bx[0] - 1) // 4] - 0.2227) < 1e-9 and abs(z[(bx[1] - 1) // 4] - 1.0863) < 1e-9, 'bearing "
      "planes')\n"
      "u = np.zeros(200); u[0::4] = 1\n"
      "chk(abs(u @ M @ u - 44.9) < 0.45, 'mass')\n"
      "k = K.copy(); k[bx-1, bx-1] += 2.5e6\n"
      "ix = np.r_[0:200:4, 2:200:4]\n"
      "import scipy.linalg as sl\n"
      "f = np.sqrt(np.abs(sl.eigh(k[np.ix_(ix, ix)], M[np.ix_(ix, ix)], eigvals_only=True)[:5])) / 2 / "
      "np.pi\n"
      "chk(np.allclose(f, r['supported_hz'].ravel(), rtol=1e-6), 'frequencies from M, K ' + str(f))\n"
      "b = sio.loadmat(d + '/bode.mat')\n"
      "chk(b['full_magnitude_dB'].shape == (300, 2), 'bode')\n"
      "print('OK')\n";
  const std::string py = dir + "/check.py";
  FILE* f = std::fopen(py.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs(script.c_str(), f);
  std::fclose(f);
  const std::string cmd = "/usr/bin/python3 " + py + " > " + dir + "/check.out 2>&1";
  const int rc = std::system(cmd.c_str());
  FILE* o = std::fopen((dir + "/check.out").c_str(), "r");
  char buf[2048] = {0};
  if (o != nullptr) {
    const std::size_t n = std::fread(buf, 1, sizeof(buf) - 1, o);
    buf[n] = 0;
    std::fclose(o);
  }
  EXPECT_EQ(rc, 0) << buf;
  EXPECT_NE(std::string(buf).find("OK"), std::string::npos) << buf;
}

TEST(ModelExportTest, BadRigFileIsAConfigError) {
  EXPECT_THROW(export_design_models("configs/rigs/does_not_exist.toml", "/tmp/x"), ConfigError);
}

}  // namespace
}  // namespace amb::rotor
