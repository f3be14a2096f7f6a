#include "sim/output_schema.hpp"

namespace shoal::sim {

namespace {

template <class Columns>
std::string header_of(const Columns& columns, std::size_t count) {
  std::string h;
  for (std::size_t k = 0; k < count; ++k) {
    if (k) h += ',';
    h += columns[k].name;
  }
  return h;
}

}  // namespace

std::string agents_csv_header(bool estimates) { return header_of(kAgentColumns, agent_columns(estimates)); }

std::string predator_csv_header() { return header_of(kPredatorColumns, kPredatorColumns.size()); }

std::string metrics_csv_header() { return header_of(kMetricsColumns, kMetricsColumns.size()); }

MetricsPartial metrics_partial_from(const double* fields) {
  MetricsPartial m;
  for (std::size_t k = 0; k < kMetricsPartialFields.size(); ++k) {
    const auto& f = kMetricsPartialFields[k];
    if (f.real)
      m.*f.real = fields[k];
    else
      m.*f.count = static_cast<std::int64_t>(fields[k]);
  }
  return m;
}

}  // namespace shoal::sim
