// The walk of kernels::for_each_within over the device cell list, shared by the queries
// (knn.comp, navigation.comp): window_visit(s) for every sorted entry s in the cells of the query
// window around (qx, qy), the CPU's pad and cell mapping, one tile run at a time
// (kernels::detail::scan_row), or for every entry when the window spans more than about 4 cells
// an entry. The including shader declares start[], entry_int[] and the uniforms table,
// entry_stride, log2_table and inv_cell, and defines window_visit; the distance test is the
// visitor's.
#include "grid.glsl"

void window_visit(uint s);

/// kernels::detail::scan_row: window_visit(s) for the entries of cell row cy, columns x0..x1, one
/// tile run at a time (entries of colliding tiles filtered out).
void scan_row(int cy, int x0, int x1) {
  int c = x0;
  while (c <= x1) {
    const int tile_end = (c & ~(kTileSide - 1)) + (kTileSide - 1);
    const int e = tile_end < x1 ? tile_end : x1;
    const uint b0 = cell_bucket(c, cy, log2_table);
    const uint b1 = b0 + uint(e - c);
    for (uint s = start[b0], end = start[b1 + 1u]; s < end; ++s) {
      const int ecx = entry_int[entry_stride + s], ecy = entry_int[2u * entry_stride + s];
      if (ecy == cy && ecx >= c && ecx <= e) window_visit(s);  // not a colliding tile's entry
    }
    c = e + 1;
  }
}

void for_each_in_window(double qx, double qy, double radius) {
  const uint m = start[table];
  precise double px = window_pad(qx, radius), py = window_pad(qy, radius);
  precise double qx0 = qx - px, qx1 = qx + px, qy0 = qy - py, qy1 = qy + py;
  const int x0 = cell_coord(qx0, inv_cell), x1 = cell_coord(qx1, inv_cell);
  const int y0 = cell_coord(qy0, inv_cell), y1 = cell_coord(qy1, inv_cell);
  const double cells = (double(x1) - double(x0) + 1.0lf) * (double(y1) - double(y0) + 1.0lf);
  if (cells > 4.0lf * double(m) + 64.0lf) {
    for (uint s = 0u; s < m; ++s) window_visit(s);  // a window wider than the fleet
    return;
  }
  for (int cy = y0; cy <= y1; ++cy) scan_row(cy, x0, x1);
}
