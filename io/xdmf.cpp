#include "io/xdmf.hpp"

#include <charconv>
#include <utility>

#include "core/output.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

// agents.xmf: one Uniform grid of n points per frame, in a temporal collection; each frame's
// geometry and fields are hyperslabs (row `frame`) of the (frames, agents) datasets. Streamed
// frame by frame into its .partial file.
void write_agents_xdmf(const fs::path& xmf, const std::string& file, const std::vector<Dataset>& sets,
                       std::uint64_t agents, std::uint64_t frames, const std::vector<double>& times) {
  AtomicFile out(xmf);
  const std::string n = std::to_string(agents), shape = std::to_string(frames) + " " + n;
  std::string o;

  o += "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
       "<!-- shoal: the trajectory in agents.h5 as a time series of points (ParaView, VisIt). -->\n"
       "<Xdmf Version=\"2.0\">\n <Domain>\n"
       "  <Grid Name=\"agents\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  // One frame's text, built once with \x01 where the frame index goes and \x02 for its time.
  auto slab = [&](const std::string& indent, const Dataset& d) {
    const bool u8 = d.size == 1;
    return indent + "<DataItem ItemType=\"HyperSlab\" Dimensions=\"1 " + n + "\" Type=\"HyperSlab\">\n" + indent +
           " <DataItem Dimensions=\"3 2\" Format=\"XML\">\x01 0 1 1 1 " + n + "</DataItem>\n" + indent +
           " <DataItem Dimensions=\"" + shape + "\" NumberType=\"" +
           (u8 ? "UChar\" Precision=\"1\"" : "Float\" Precision=\"8\"") + " Format=\"HDF\">" + file + ":/" + d.name +
           "</DataItem>\n" + indent + "</DataItem>\n";
  };
  std::string t =
      "   <Grid Name=\"frame \x01\" GridType=\"Uniform\">\n    <Time Value=\"\x02\" />\n"
      "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" +
      n + "\" NodesPerElement=\"1\" />\n    <Geometry GeometryType=\"X_Y_Z\">\n" + slab("     ", sets[2]) +
      slab("     ", sets[3]) + "     <DataItem Dimensions=\"" + n +
      "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" + file + ":/z</DataItem>\n    </Geometry>\n";
  t += "    <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"" + n +
       "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" + file + ":/id</DataItem>\n    </Attribute>\n";
  for (std::size_t d = 4; d < sets.size(); ++d)
    t += "    <Attribute Name=\"" + std::string(sets[d].name) + "\" AttributeType=\"Scalar\" Center=\"Node\">\n" +
         slab("     ", sets[d]) + "    </Attribute>\n";
  t += "   </Grid>\n";
  std::vector<std::pair<std::string, char>> pieces;  // text, then the marker after it (0 at the end)
  for (std::size_t at = 0;;) {
    const std::size_t m = t.find_first_of("\x01\x02", at);
    pieces.emplace_back(t.substr(at, m == std::string::npos ? std::string::npos : m - at),
                        m == std::string::npos ? '\0' : t[m]);
    if (m == std::string::npos) break;
    at = m + 1;
  }
  out.write(o);
  o.clear();
  char fbuf[32], tbuf[64];
  for (std::uint64_t f = 0; f < frames; ++f) {
    const std::string_view fs(fbuf, static_cast<std::size_t>(std::to_chars(fbuf, fbuf + sizeof fbuf, f).ptr - fbuf));
    const std::string_view ts(tbuf,
                              static_cast<std::size_t>(std::to_chars(tbuf, tbuf + sizeof tbuf, times[f]).ptr - tbuf));
    for (const auto& [text, marker] : pieces) {
      out.write(text);
      if (marker == '\x01')
        out.write(fs);
      else if (marker == '\x02')
        out.write(ts);
    }
  }
  o += "  </Grid>\n </Domain>\n</Xdmf>\n";
  out.write(o);
  out.commit();
}

}  // namespace shoal::sim
