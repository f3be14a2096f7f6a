#include "io/hdf5_trajectory.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "scene/scene_schema.hpp"
#include "shoal/version.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

hid_t Hdf5Trajectory::make_dataset(const char* name, hid_t type, int rank, const hsize_t* dims, const hsize_t* maxdims,
                                   const hsize_t* chunk, bool filters) {
  const hid_t space = checked(H5Screate_simple(rank, dims, maxdims), "dataspace");
  const hid_t dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), "property list");
  check(H5Pset_chunk(dcpl, rank, chunk), "chunking");
  if (filters && level_ > 0) {
    check(H5Pset_shuffle(dcpl), "shuffle");
    check(H5Pset_deflate(dcpl, static_cast<unsigned>(level_)), "deflate");
  }
  const hid_t id = H5Dcreate2(file_, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  H5Pclose(dcpl);
  H5Sclose(space);
  return checked(id, "dataset creation");
}

void Hdf5Trajectory::create(const fs::path& at) {
  // Never through a link planted at the .partial name: remove whatever is there (itself, not
  // its target) and create exclusively (HDF5's EXCL is O_CREAT | O_EXCL, which follows no link).
  if (::unlink(at.c_str()) != 0 && errno != ENOENT) {
    const int e = errno;
    throw OutputError(at.string() + ": cannot remove the stale temporary file: " + std::strerror(e));
  }
  file_ = H5Fcreate(at.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);
  if (file_ < 0) throw OutputError(path_.string() + ": cannot create file: " + hdf5_reason());
  shuffle_ = level_ > 0;
  for (Dataset& d : sets_) {
    const hsize_t dims[2] = {0, n_}, maxdims[2] = {H5S_UNLIMITED, n_};
    const hsize_t chunk[2] = {d.per_agent ? chunk_frames_ : hsize_t{1024}, chunk_agents_};
    d.id = make_dataset(d.name, d.type, d.per_agent ? 2 : 1, dims, maxdims, chunk, true);
    attribute(d.id, "units", d.units);
    attribute(d.id, "description", d.doc);
  }
  for (const Dataset& d : sets_)
    if (!d.column->legend.empty()) attribute(d.id, "legend", d.column->legend.data());
  // /id and /z: per-agent constants, so that XDMF readers get ids and a z = 0 plane.
  {
    const hsize_t dims[1] = {n_}, chunk[1] = {std::min<hsize_t>(std::max<hsize_t>(n_, 1), kChunkElements)};
    std::vector<std::int64_t> ids(n_);
    for (std::size_t i = 0; i < n_; ++i) ids[i] = static_cast<std::int64_t>(i);
    const std::vector<double> zeros(n_, 0.0);
    const hid_t id = make_dataset("id", H5T_NATIVE_INT64, 1, dims, dims, chunk, true);
    const hid_t z = make_dataset("z", H5T_NATIVE_DOUBLE, 1, dims, dims, chunk, true);
    herr_t r = n_ > 0 ? H5Dwrite(id, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids.data()) : 0;
    if (r >= 0 && n_ > 0) r = H5Dwrite(z, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
    const AgentColumn& id_column = kAgentColumns[agent_column("id")];
    attribute(id, "units", id_column.unit.data());
    attribute(id, "description", id_column.description.data());
    attribute(z, "units", "m");
    attribute(z, "description", "zeros: the model is planar; z for 3-D readers (agents.xmf)");
    H5Dclose(id);
    H5Dclose(z);
    check(r, "write");
  }
  attribute(file_, "layout",
            "shoal agents.h5 v2: /t, /step (frames); /<column> (frames, agents); /id, /z (agents); "
            "agents.xmf describes it for ParaView and VisIt");
  int_attribute(file_, "agents", static_cast<std::int64_t>(n_));
  int_attribute(file_, "chunk_frames", static_cast<std::int64_t>(chunk_frames_));
  attribute(file_, "run_id", run_id_.empty() ? " " : run_id_.c_str());  // binds it to its checkpoints
}

// The run's provenance on the root group: the scene text, every resolved parameter, the seed.
void Hdf5Trajectory::scene_attributes(const Scene& scene) {
  SceneParams p = scene.params;
  std::string params;
  for (const KeySpec& k : scene_keys()) params += std::string(k.key) + " = " + value_text(k, p) + "\n";
  std::string overrides;
  for (const std::string& o : scene.overrides) overrides += o + "\n";
  attribute(file_, "scene", scene.text.empty() ? " " : scene.text.c_str());
  attribute(file_, "scene_path", scene.origin.empty() ? " " : scene.origin.c_str());
  attribute(file_, "scene_sha256", scene.sha256.empty() ? " " : scene.sha256.c_str());
  attribute(file_, "overrides", overrides.empty() ? " " : overrides.c_str());
  attribute(file_, "parameters", params.c_str());
  attribute(file_, "shoal_version", (std::string(kVersion) + " (" + kGitRevision + ")").c_str());
  int_attribute(file_, "seed", p.scene.seed);
  real_attribute(file_, "dt", p.scene.dt);
  real_attribute(file_, "h", scene.h());
  int_attribute(file_, "output_every", p.output.every);
}

void Hdf5Trajectory::attribute(hid_t on, const char* name, const char* value) {
  const hid_t type = checked(H5Tcopy(H5T_C_S1), "string type");
  H5Tset_size(type, std::max<std::size_t>(1, std::strlen(value)));
  const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
  const hid_t a = checked(H5Acreate2(on, name, type, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
  check(H5Awrite(a, type, value), "attribute");
  H5Aclose(a);
  H5Sclose(scalar);
  H5Tclose(type);
}

void Hdf5Trajectory::int_attribute(hid_t on, const char* name, std::int64_t v) {
  const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
  const hid_t a = checked(H5Acreate2(on, name, H5T_NATIVE_INT64, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
  check(H5Awrite(a, H5T_NATIVE_INT64, &v), "attribute");
  H5Aclose(a);
  H5Sclose(scalar);
}

void Hdf5Trajectory::real_attribute(hid_t on, const char* name, double v) {
  const hid_t scalar = checked(H5Screate(H5S_SCALAR), "dataspace");
  const hid_t a = checked(H5Acreate2(on, name, H5T_NATIVE_DOUBLE, scalar, H5P_DEFAULT, H5P_DEFAULT), "attribute");
  check(H5Awrite(a, H5T_NATIVE_DOUBLE, &v), "attribute");
  H5Aclose(a);
  H5Sclose(scalar);
}

}  // namespace shoal::sim
