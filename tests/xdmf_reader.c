/* A small XDMF + HDF5 reader in plain C, as a ParaView-like consumer sees agents.xmf: it follows
 * the XML (temporal collection of grids, each with its Time, an X_Y_Z geometry and node
 * attributes given as hyperslabs of HDF5 datasets) and reads every value through the HDF5 C
 * API, then prints the trajectory in the layout of agents.csv (step from /step of the frame the
 * hyperslabs name). test_io_hdf5 checks that this output equals the CSV of the same run.
 *
 * usage: xdmf_reader RUN_DIR   (reads RUN_DIR/agents.xmf; the HDF5 file is the one it names)
 * exit status: 0 ok, 1 on any inconsistency (message on stderr). */
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_FIELDS 32

static const char* kColumns[] = {"theta", "u1", "u2", "xd", "yd", "thetad", "vd", "wd", "zx", "zy", "ztheta", "mode"};
enum { kNumColumns = sizeof kColumns / sizeof kColumns[0] };

static void die(const char* what, const char* detail) {
  fprintf(stderr, "xdmf_reader: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
  exit(1);
}

static char* slurp(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) die("cannot open", path);
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char* s = malloc((size_t)n + 1);
  if (!s || fread(s, 1, (size_t)n, f) != (size_t)n) die("cannot read", path);
  s[n] = 0;
  fclose(f);
  return s;
}

/* One dataset referenced by the XML ("agents.h5:/x"), opened once and read row by row. */
typedef struct {
  char name[64];
  hid_t id;
  hsize_t dims[2];
  int rank;
} Source;

static Source sources[MAX_FIELDS];
static int nsources = 0;
static hid_t file = -1;
static char file_name[512];

static Source* source(const char* dir, const char* ref) {
  const char* colon = strstr(ref, ":/");
  if (!colon) die("HDF reference without ':/'", ref);
  if (file < 0) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%.*s", dir, (int)(colon - ref), ref);
    snprintf(file_name, sizeof file_name, "%.*s", (int)(colon - ref), ref);
    file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file < 0) die("cannot open the HDF5 file", path);
  } else if (strncmp(ref, file_name, (size_t)(colon - ref)) != 0) {
    die("more than one HDF5 file referenced", ref);
  }
  char name[64];
  size_t len = strcspn(colon + 2, "<");
  if (len >= sizeof name) die("dataset name too long", ref);
  memcpy(name, colon + 2, len);
  name[len] = 0;
  for (int i = 0; i < nsources; ++i)
    if (strcmp(sources[i].name, name) == 0) return &sources[i];
  if (nsources == MAX_FIELDS) die("too many datasets", name);
  Source* s = &sources[nsources++];
  strcpy(s->name, name);
  s->id = H5Dopen2(file, name, H5P_DEFAULT);
  if (s->id < 0) die("no such dataset", name);
  hid_t space = H5Dget_space(s->id);
  s->rank = H5Sget_simple_extent_dims(space, s->dims, NULL);
  H5Sclose(space);
  return s;
}

/* Reads `count` values of a hyperslab row (start row `row`) or of a whole 1-D dataset. */
static void read_values(Source* s, long row, hsize_t count, double* out) {
  hid_t space = H5Dget_space(s->id);
  hsize_t mem_dims[1] = {count};
  if (s->rank == 2) {
    if (row < 0 || (hsize_t)row >= s->dims[0] || s->dims[1] != count) die("hyperslab outside the dataset", s->name);
    hsize_t start[2] = {(hsize_t)row, 0}, cnt[2] = {1, count};
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, cnt, NULL);
  } else if (s->dims[0] != count) {
    die("1-D dataset of the wrong length", s->name);
  }
  hid_t mem = H5Screate_simple(1, mem_dims, NULL);
  if (H5Dread(s->id, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, out) < 0) die("read failed", s->name);
  H5Sclose(mem);
  H5Sclose(space);
}

/* The value of attribute `key="..."` inside the tag starting at `tag`. */
static long attr_long(const char* tag, const char* key) {
  const char* end = strchr(tag, '>');
  const char* at = strstr(tag, key);
  if (!at || at > end) die("missing XML attribute", key);
  return strtol(at + strlen(key), NULL, 10);
}

/* A field: either a HyperSlab DataItem (start row in its first child) or a plain HDF DataItem. */
static const char* read_field(const char* dir, const char* p, hsize_t n, double* out, long* row_out) {
  const char* item = strstr(p, "<DataItem");
  if (!item) die("DataItem missing", NULL);
  long row = -1;
  const char* ref;
  const char* kind = strstr(item, "ItemType=\"HyperSlab\"");
  if (kind && kind < strchr(item, '>')) {
    const char* sel = strstr(item + 1, "<DataItem");
    const char* text = strchr(sel, '>') + 1;
    /* start, stride, count (rows, columns); strtol, not sscanf, which measures the whole rest of the file. */
    long v[6];
    char* end = (char*)text;
    for (int k = 0; k < 6; ++k) {
      const char* from = end;
      v[k] = strtol(from, &end, 10);
      if (end == from) die("bad hyperslab selection", NULL);
    }
    const long start_row = v[0], start_col = v[1], stride_r = v[2], stride_c = v[3], count_r = v[4], count_c = v[5];
    if (start_col != 0 || stride_r != 1 || stride_c != 1 || count_r != 1 || (hsize_t)count_c != n)
      die("hyperslab is not one whole frame", NULL);
    row = start_row;
    const char* data = strstr(sel + 1, "<DataItem");
    ref = strchr(data, '>') + 1;
    p = strstr(data, "</DataItem>") + 11;
    p = strstr(p, "</DataItem>") + 11;
  } else {
    ref = strchr(item, '>') + 1;
    p = strstr(item, "</DataItem>") + 11;
  }
  read_values(source(dir, ref), row, n, out);
  if (row_out) *row_out = row;
  return p;
}

int main(int argc, char** argv) {
  if (argc != 2) die("usage: xdmf_reader RUN_DIR", NULL);
  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
  char path[1024];
  snprintf(path, sizeof path, "%s/agents.xmf", argv[1]);
  char* xml = slurp(path);
  const char* p = strstr(xml, "CollectionType=\"Temporal\"");
  if (!p) die("no temporal collection", path);
  printf("step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode\n");
  double* fields[3 + kNumColumns + 1];
  hsize_t n = 0;
  long frames = 0;
  while ((p = strstr(p, "<Grid Name=\"frame")) != NULL) {
    const char* time = strstr(p, "<Time Value=\"");
    double t = strtod(time + 13, NULL);
    const char* topo = strstr(p, "<Topology");
    const char* poly = strstr(topo, "TopologyType=\"Polyvertex\"");
    if (!poly || poly > strchr(topo, '>')) die("not a Polyvertex topology", NULL);
    hsize_t count = (hsize_t)attr_long(topo, "NumberOfElements=\"");
    if (n == 0) {
      n = count;
      for (int i = 0; i < 3 + kNumColumns + 1; ++i) fields[i] = malloc(n * sizeof(double));
    } else if (count != n) {
      die("frames differ in size", NULL);
    }
    const char* geo = strstr(p, "<Geometry GeometryType=\"X_Y_Z\">");
    if (!geo) die("no X_Y_Z geometry", NULL);
    long row = -1, row_y = -1;
    const char* q = read_field(argv[1], geo, n, fields[0], &row); /* x */
    q = read_field(argv[1], q, n, fields[1], &row_y);             /* y */
    q = read_field(argv[1], q, n, fields[2], NULL);               /* z */
    if (row != row_y) die("x and y from different frames", NULL);
    for (hsize_t i = 0; i < n; ++i)
      if (fields[2][i] != 0.0) die("z is not zero", NULL);
    const char* grid_end = strstr(q, "</Grid>");
    int found = 0;
    double* id = fields[3 + kNumColumns];
    for (const char* a = strstr(q, "<Attribute Name=\""); a && a < grid_end; a = strstr(a + 1, "<Attribute Name=\"")) {
      char name[64];
      size_t len = strcspn(a + 17, "\"");
      if (len >= sizeof name) die("attribute name too long", NULL);
      memcpy(name, a + 17, len);
      name[len] = 0;
      const char* center = strstr(a, "Center=\"Node\"");
      if (!center || center > strchr(a, '>')) die("attribute not on nodes", name);
      long arow = -1;
      if (strcmp(name, "id") == 0) {
        read_field(argv[1], a, n, id, NULL);
        found |= 1 << kNumColumns;
        continue;
      }
      int c = 0;
      while (c < kNumColumns && strcmp(kColumns[c], name) != 0) ++c;
      if (c == kNumColumns) die("unexpected attribute", name);
      read_field(argv[1], a, n, fields[3 + c], &arow);
      if (arow != row) die("attribute from another frame", name);
      found |= 1 << c;
    }
    if (found != (1 << (kNumColumns + 1)) - 1) die("a field is missing from a frame", NULL);
    double step = 0;
    {
      /* The navigation step of this frame: /step at the row the hyperslabs select. */
      char ref[600];
      snprintf(ref, sizeof ref, "%s:/step<", file_name);
      Source* s = source(argv[1], ref);
      hid_t space = H5Dget_space(s->id);
      hsize_t start[1] = {(hsize_t)row}, one[1] = {1};
      H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, one, NULL);
      hid_t mem = H5Screate_simple(1, one, NULL);
      if (H5Dread(s->id, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &step) < 0) die("read failed", "step");
      H5Sclose(mem);
      H5Sclose(space);
    }
    for (hsize_t i = 0; i < n; ++i) {
      printf("%.17g,%.17g,%.17g,%.17g,%.17g", step, t, id[i], fields[0][i], fields[1][i]);
      for (int c = 0; c < kNumColumns; ++c) printf(",%.17g", fields[3 + c][i]);
      printf("\n");
    }
    ++frames;
    p = grid_end;
  }
  if (frames == 0) die("no frames", path);
  for (int i = 0; i < nsources; ++i) H5Dclose(sources[i].id);
  if (file >= 0) H5Fclose(file);
  free(xml);
  return 0;
}
