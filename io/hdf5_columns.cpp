#include "io/hdf5_columns.hpp"

namespace shoal::sim {

std::vector<H5Column> agents_h5_datasets(bool estimates) {
  std::vector<H5Column> out;
  out.push_back({&kAgentColumns[agent_column("t")], false});
  out.push_back({&kAgentColumns[agent_column("step")], false});
  for (const AgentColumn& c : kAgentColumns)
    if (c.source != RowSource::kStep && c.source != RowSource::kTime && c.source != RowSource::kId &&
        (estimates || !c.estimate))
      out.push_back({&c, true});
  return out;
}

hid_t native_type(ValueType t) {
  return t == ValueType::kFloat64 ? H5T_NATIVE_DOUBLE : t == ValueType::kInt64 ? H5T_NATIVE_INT64 : H5T_NATIVE_UINT8;
}

std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
        if (n == 0 && e->desc) *static_cast<std::string*>(out) = e->desc;
        return 0;
      },
      &reason);
  H5Eclear2(H5E_DEFAULT);
  // The sec2 driver puts the OS's message at the end: "... error message = 'No space left on device'".
  const auto at = reason.find("error message = '");
  if (at != std::string::npos) {
    reason = reason.substr(at + 17);
    reason = reason.substr(0, reason.find('\''));
  }
  return reason.empty() ? "unknown HDF5 error" : reason;
}

}  // namespace shoal::sim
