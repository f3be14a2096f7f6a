// agents.h5 + agents.xmf as outside tools read them: a plain C reader (tests/xdmf_reader.c) that
// follows the XDMF to the HDF5 datasets prints the same numbers as agents.csv of the same run,
// for uncompressed and deflated files spanning several chunk rows; the file carries the scene,
// the resolved parameters, the seed and per-dataset units.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/trajectory_reader.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal::test;

namespace {

fs::path temp_dir(const std::string& name) { return fresh_temp_dir("shoal_io_", name); }

// Every field of a CSV text as a double (empty = NaN), row by row.
std::vector<std::vector<double>> numbers(const std::string& text, std::string& header) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::getline(in, header);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::size_t start = 0;
    while (true) {
      const std::size_t end = line.find(',', start);
      const std::string f = line.substr(start, end == std::string::npos ? std::string::npos : end - start);
      r.push_back(f.empty() ? std::nan("") : std::stod(f));
      if (end == std::string::npos) break;
      start = end + 1;
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string string_attribute(hid_t on, const char* name) {
  const hid_t a = H5Aopen(on, name, H5P_DEFAULT);
  if (a < 0) return "<missing " + std::string(name) + ">";
  const hid_t type = H5Aget_type(a);
  std::string v(H5Tget_size(type), '\0');
  H5Aread(a, type, v.data());
  H5Tclose(type);
  H5Aclose(a);
  return v;
}

std::int64_t int_attribute(hid_t on, const char* name) {
  std::int64_t v = -1;
  const hid_t a = H5Aopen(on, name, H5P_DEFAULT);
  H5Aread(a, H5T_NATIVE_INT64, &v);
  H5Aclose(a);
  return v;
}

const std::string kScene = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/predator_q1_49.toml";
// 6 frames a navigation step for 500 steps: 3001 frames, more than two chunk rows of 49 agents.
const std::string kArgs = " --no-plots --quiet --set scene.duration=150 --set output.every=5 --set scene.seed=7";

}  // namespace

TEST(IoHdf5, XdmfReaderSeesTheCsvNumbersUncompressedAndDeflated) {
  const fs::path csv = temp_dir("csv");
  ASSERT_EQ(sh_stdout(std::string(SHOAL_BINARY) + " run " + kScene + " --out " + csv.string() + kArgs).code, 0);
  std::string csv_header;
  const auto want = numbers(slurp(csv / "agents.csv"), csv_header);
  ASSERT_EQ(want.size(), 3001u * 49u);
  for (const char* deflate : {"0", "1"}) {
    const fs::path h5 = temp_dir(std::string("h5_") + deflate);
    const Result run = sh_stdout(std::string(SHOAL_BINARY) + " run " + kScene + " --out " + h5.string() + kArgs +
                                 " --set output.format=hdf5 --set output.deflate=" + deflate + " 2>&1");
    ASSERT_EQ(run.code, 0) << run.out;
    ASSERT_TRUE(fs::exists(h5 / "agents.xmf"));
    const Result read = sh_stdout(std::string(SHOAL_XDMF_READER) + " " + h5.string());
    ASSERT_EQ(read.code, 0) << read.out.substr(0, 400);
    std::string header;
    const auto got = numbers(read.out, header);
    EXPECT_EQ(header, csv_header);
    ASSERT_EQ(got.size(), want.size()) << "deflate " << deflate;
    std::size_t differ = 0;
    for (std::size_t r = 0; r < want.size(); ++r)
      for (std::size_t c = 0; c < want[r].size(); ++c)
        if (!(got[r][c] == want[r][c] || (std::isnan(got[r][c]) && std::isnan(want[r][c])))) {
          if (differ++ < 5)
            ADD_FAILURE() << "deflate " << deflate << ": row " << r << " column " << c << ": " << got[r][c] << " vs "
                          << want[r][c];
        }
    EXPECT_EQ(differ, 0u);
    fs::remove_all(h5);
  }
  fs::remove_all(csv);
}

TEST(IoHdf5, FileCarriesSceneParametersSeedAndUnits) {
  const fs::path h5 = temp_dir("attrs");
  const Result run =
      sh_stdout(std::string(SHOAL_BINARY) + " run " + kScene + " --out " + h5.string() +
                " --no-plots --quiet --set scene.duration=3 --set scene.seed=42 --set output.format=hdf5 2>&1");
  ASSERT_EQ(run.code, 0) << run.out;
  const hid_t f = H5Fopen((h5 / "agents.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(string_attribute(f, "scene"), slurp(kScene));
  EXPECT_EQ(int_attribute(f, "seed"), 42);
  EXPECT_EQ(int_attribute(f, "agents"), 49);
  const std::string params = string_attribute(f, "parameters");
  EXPECT_NE(params.find("scene.seed = 42\n"), std::string::npos) << params;
  EXPECT_NE(params.find("predator.enabled = true\n"), std::string::npos) << params;
  EXPECT_EQ(string_attribute(f, "overrides"), "scene.duration=3\nscene.seed=42\noutput.format=hdf5\n");
  const std::pair<const char*, const char*> units[] = {
      {"t", "s"}, {"x", "m"}, {"theta", "rad"}, {"u1", "m/s"}, {"u2", "rad/s"}, {"ztheta", "rad"}, {"mode", "1"}};
  for (const auto& [name, unit] : units) {
    const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    ASSERT_GE(d, 0) << name;
    EXPECT_EQ(string_attribute(d, "units"), unit) << name;
    if (std::string(name) == "mode") {
      EXPECT_EQ(string_attribute(d, "legend"), "0 forage, 1 evade, 2 captured");
    }
    // Chunks of many frames: the whole 11-frame run in one chunk row.
    if (std::string(name) == "x") {
      const hid_t dcpl = H5Dget_create_plist(d);
      hsize_t chunk[2] = {0, 0};
      EXPECT_EQ(H5Pget_chunk(dcpl, 2, chunk), 2);
      EXPECT_EQ(chunk[0], 11u);
      EXPECT_EQ(chunk[1], 49u);
      H5Pclose(dcpl);
    }
    H5Dclose(d);
  }
  H5Fclose(f);
  fs::remove_all(h5);
}

// A run stopped by the numerical guard cuts agents.h5 back to the step before, as agents.csv;
// agents.xmf describes only the frames kept.
TEST(IoHdf5, FailedRunKeepsTheSameFramesAsTheCsv) {
  const std::string args = std::string(" run ") + SHOAL_SOURCE_DIR +
                           "/scenes/thesis/single_q1.toml --no-plots --quiet --set scene.integrator=rk4 "
                           "--set control.k1=1e6 --set scene.substeps=1 --set output.every=1";
  const fs::path csv = temp_dir("nan_csv"), h5 = temp_dir("nan_h5");
  ASSERT_EQ(sh_stdout(std::string(SHOAL_BINARY) + args + " --out " + csv.string() + " 2>&1").code, 1);
  ASSERT_EQ(
      sh_stdout(std::string(SHOAL_BINARY) + args + " --out " + h5.string() + " --set output.format=hdf5 2>&1").code, 1);
  const Result read = sh_stdout(std::string(SHOAL_XDMF_READER) + " " + h5.string());
  ASSERT_EQ(read.code, 0) << read.out;
  std::string a, b;
  const auto got = numbers(read.out, a), want = numbers(slurp(csv / "agents.csv"), b);
  ASSERT_EQ(got.size(), want.size());
  ASSERT_GT(got.size(), 2u);
  for (std::size_t r = 0; r < want.size(); ++r) EXPECT_EQ(got[r], want[r]) << "row " << r;
  fs::remove_all(csv);
  fs::remove_all(h5);
}

// output.estimates = true: agents.csv gains wf_x,wf_y,wp_x,wp_y and agents.h5 the same datasets;
// both read back (sim::open_trajectory, what shoal render uses) to the same numbers, the food
// estimate near the food; without the key the files are as before (no estimate columns).
TEST(IoHdf5, EstimatesAreStoredOnRequestAndReadBackEqual) {
  const std::string args = " --no-plots --quiet --set scene.duration=6 --set output.estimates=true 2>&1";
  const fs::path csv = temp_dir("est_csv"), h5 = temp_dir("est_h5"), plain = temp_dir("est_plain");
  ASSERT_EQ(sh_stdout(std::string(SHOAL_BINARY) + " run " + kScene + " --out " + csv.string() + args).code, 0);
  ASSERT_EQ(sh_stdout(std::string(SHOAL_BINARY) + " run " + kScene + " --out " + h5.string() + args +
                      " --set output.format=hdf5")
                .code,
            0);
  ASSERT_EQ(sh_stdout(std::string(SHOAL_BINARY) + " run " + kScene + " --out " + plain.string() +
                      " --no-plots --quiet --set scene.duration=6")
                .code,
            0);
  std::string header;
  numbers(slurp(csv / "agents.csv"), header);
  EXPECT_EQ(header, "step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode,wf_x,wf_y,wp_x,wp_y");
  numbers(slurp(plain / "agents.csv"), header);
  EXPECT_EQ(header, "step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode");
  auto a = shoal::sim::open_trajectory(csv);
  auto b = shoal::sim::open_trajectory(h5);
  auto c = shoal::sim::open_trajectory(plain);
  shoal::sim::TrajectoryFrame fa, fb, fc;
  std::size_t frames = 0;
  double worst_food = 0;
  while (a->next(fa)) {
    ASSERT_TRUE(b->next(fb));
    ASSERT_TRUE(c->next(fc));
    ASSERT_EQ(fa.wf_x.size(), 49u);
    EXPECT_TRUE(fc.wf_x.empty());
    EXPECT_EQ(fa.x, fc.x);  // the same run: storing the estimates changes nothing else
    EXPECT_EQ(fa.wf_x, fb.wf_x);
    EXPECT_EQ(fa.wf_y, fb.wf_y);
    EXPECT_EQ(fa.wp_x, fb.wp_x);
    EXPECT_EQ(fa.wp_y, fb.wp_y);
    for (std::size_t i = 0; i < fa.size(); ++i)
      worst_food = std::max(worst_food, std::hypot(fa.wf_x[i] - 118, fa.wf_y[i] - 118));
    ++frames;
  }
  EXPECT_FALSE(b->next(fb));
  EXPECT_EQ(frames, 21u);
  EXPECT_GT(worst_food, 0);   // noisy measurements: not the truth
  EXPECT_LT(worst_food, 10);  // but an estimate of it
  fs::remove_all(csv);
  fs::remove_all(h5);
  fs::remove_all(plain);
}
