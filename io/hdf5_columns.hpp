#pragma once
// What the writer, the reader and the resume verifier of agents.h5 share (inside io/ only: it
// includes hdf5.h, which io/ links privately): its datasets in order, from the output schema
// (sim/output_schema.hpp), and the HDF5 error stack's reason.
#include <hdf5.h>

#include <cstddef>
#include <string>
#include <vector>

#include "sim/output_schema.hpp"

namespace shoal::sim {

/// One dataset of agents.h5: a column of the schema, (frames) or (frames, agents).
struct H5Column {
  const AgentColumn* column;  ///< its entry in kAgentColumns
  bool per_agent;             ///< shape (frames, agents), else (frames)
  std::size_t size() const { return value_size(column->type); }
  const char* name() const { return column->name.data(); }  // the schema's names are literals
};

/// agents.h5's datasets in order: /t and /step, then every per-agent column of agents.csv in its
/// order (the id is /id, written apart), the estimates only with `estimates`.
std::vector<H5Column> agents_h5_datasets(bool estimates);

/// The native HDF5 type of a value type.
hid_t native_type(ValueType t);

/// The innermost message of the HDF5 error stack (for a write error, the OS's reason).
std::string hdf5_reason();

}  // namespace shoal::sim
