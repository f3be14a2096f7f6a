#include "sim/output_schema.hpp"

#include <cctype>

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

std::vector<std::string> metrics_partial_defines() {
  std::vector<std::string> out;
  for (std::size_t k = 0; k < kMetricsPartialFields.size(); ++k) {
    std::string name(kMetricsPartialFields[k].name);
    for (char& ch : name) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    out.push_back("PART_" + name + " " + std::to_string(k) + "u");
  }
  out.push_back("PART_FIELDS " + std::to_string(kMetricsPartialFields.size()) + "u");
  return out;
}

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
