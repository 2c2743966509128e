// The MATLAB Level 5 MAT-file export of hsd/controller/export.h, written
// with matio where the build found it (HSD_HAVE_MATIO). matio is opened with
// dlopen on the first export, not linked: its HDF5 and curl dependencies
// are some thirty shared libraries whose loading would otherwise cost every
// hsd process, most of which never write a .mat file.
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "hsd/controller/export.h"

#ifdef HSD_HAVE_MATIO
#include <matio.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "hsd/model/internal/shared_library.h"
#endif

namespace hsd {

#ifdef HSD_HAVE_MATIO
namespace {

// The matio functions the export calls, resolved from HSD_MATIO_SONAME.
struct Matio {
  decltype(&Mat_CreateVer) create_ver = nullptr;
  decltype(&Mat_Close) close = nullptr;
  decltype(&Mat_VarCreate) var_create = nullptr;
  decltype(&Mat_VarCreateStruct) var_create_struct = nullptr;
  decltype(&Mat_VarFree) var_free = nullptr;
  decltype(&Mat_VarSetCell) var_set_cell = nullptr;
  decltype(&Mat_VarSetStructFieldByName) var_set_struct_field = nullptr;
  decltype(&Mat_VarWrite) var_write = nullptr;
  // Empty when every function resolved; else what dlopen or dlsym said.
  std::string error;
};

const Matio& LoadMatio() {
  static const Matio api = [] {
    Matio m;
    internal::SharedLibrary lib(HSD_MATIO_SONAME);
    lib.Resolve("Mat_CreateVer", &m.create_ver);
    lib.Resolve("Mat_Close", &m.close);
    lib.Resolve("Mat_VarCreate", &m.var_create);
    lib.Resolve("Mat_VarCreateStruct", &m.var_create_struct);
    lib.Resolve("Mat_VarFree", &m.var_free);
    lib.Resolve("Mat_VarSetCell", &m.var_set_cell);
    lib.Resolve("Mat_VarSetStructFieldByName", &m.var_set_struct_field);
    lib.Resolve("Mat_VarWrite", &m.var_write);
    m.error = lib.error();
    return m;
  }();
  return api;
}

// The loaded functions, or an error saying why a .mat file cannot be made.
const Matio& Api() {
  const Matio& m = LoadMatio();
  if (!m.error.empty()) {
    throw std::runtime_error("cannot load matio for the .mat export (" +
                             m.error + "); use --format m or json");
  }
  return m;
}

// One variable of the tree being built; the tree's root frees the rest
// (Mat_VarFree frees a struct's fields and a cell's elements).
struct VarDeleter {
  void operator()(matvar_t* v) const { Api().var_free(v); }
};
using Var = std::unique_ptr<matvar_t, VarDeleter>;

Var Checked(matvar_t* v) {
  if (v == nullptr) {
    throw std::runtime_error("matio could not build a .mat variable");
  }
  return Var(v);
}

Var Matrix(std::size_t rows, std::size_t cols, std::vector<double> data) {
  std::size_t dims[2] = {rows, cols};
  return Checked(Api().var_create(nullptr, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                                  data.data(), 0));
}

Var Scalar(double v) { return Matrix(1, 1, {v}); }

Var Text(const std::string& s) {
  std::size_t dims[2] = {1, s.size()};
  std::string copy = s;
  return Checked(Api().var_create(nullptr, MAT_C_CHAR, MAT_T_UINT8, 2, dims,
                                  copy.data(), 0));
}

// A 1x1 struct of the given fields, which it takes over.
Var Struct(const std::vector<std::string>& names, std::vector<Var> fields) {
  std::vector<std::string> matlab;
  std::vector<const char*> c_names;
  for (const std::string& n : names) matlab.push_back(MatlabName(n));
  for (const std::string& n : matlab) c_names.push_back(n.c_str());
  std::size_t dims[2] = {1, 1};
  Var s = Checked(Api().var_create_struct(
      nullptr, 2, dims, c_names.data(), static_cast<unsigned>(c_names.size())));
  for (std::size_t i = 0; i < fields.size(); ++i) {
    Api().var_set_struct_field(s.get(), matlab[i].c_str(), 0,
                               fields[i].release());
  }
  return s;
}

// A 1xN cell of strings.
Var Cell(const std::vector<std::string>& items) {
  std::size_t dims[2] = {1, items.size()};
  Var c = Checked(
      Api().var_create(nullptr, MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0));
  for (std::size_t i = 0; i < items.size(); ++i) {
    Api().var_set_cell(c.get(), static_cast<int>(i), Text(items[i]).release());
  }
  return c;
}

// MATLAB stores matrices by column.
Var SquareMatrix(const std::vector<std::vector<double>>& m) {
  const std::size_t n = m.size();
  std::vector<double> data(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) data[j * n + i] = m[i][j];
  }
  return Matrix(n, n, data);
}

// The struct hsd of the m export: params, units, std, gains, fitted,
// correlation and covariance, the fields of the json export (NaN where
// json writes null; gains and the matrices only when present).
Var ExportStruct(const ExportTable& t) {
  std::vector<std::string> names;
  std::vector<Var> fields;
  auto values = [](const std::vector<ExportValue>& vs, bool std_only) {
    std::vector<std::string> keys;
    std::vector<Var> v;
    for (const ExportValue& e : vs) {
      if (std_only && std::isnan(e.std)) continue;
      keys.push_back(e.key);
      v.push_back(Scalar(std_only ? e.std : e.value));
    }
    return Struct(keys, std::move(v));
  };
  names.push_back("params");
  fields.push_back(values(t.params, false));
  std::vector<std::string> keys;
  std::vector<Var> units;
  for (const ExportValue& e : t.params) {
    keys.push_back(e.key);
    units.push_back(Text(e.unit));
  }
  names.push_back("units");
  fields.push_back(Struct(keys, std::move(units)));
  names.push_back("std");
  fields.push_back(values(t.params, true));
  if (!t.gains.empty()) {
    names.push_back("gains");
    fields.push_back(values(t.gains, false));
  }
  names.push_back("fitted");
  fields.push_back(Cell(t.fitted));
  if (!t.correlation.empty()) {
    names.push_back("correlation");
    fields.push_back(SquareMatrix(t.correlation));
    names.push_back("covariance");
    fields.push_back(SquareMatrix(t.covariance));
  }
  Var root = Struct(names, std::move(fields));
  root->name = strdup("hsd");
  return root;
}

}  // namespace

std::string FormatMatExport(const ExportTable& table) {
  Api();  // a missing matio is said before any file is made
  // matio writes files only: a private temporary one, read back.
  std::string path =
      (std::filesystem::temp_directory_path() / "hsd-export-XXXXXX").string();
  const int fd = mkstemp(path.data());
  if (fd < 0) throw std::runtime_error("cannot create a temporary .mat file");
  close(fd);
  struct Remove {
    std::string path;
    ~Remove() { std::remove(path.c_str()); }
  } remove{path};
  Var root = ExportStruct(table);
  // A fixed header (matio's default names the time): the same table gives
  // the same bytes. matio keeps 115 characters of it, then a NUL.
  std::string header = "MATLAB 5.0 MAT-file, written by hsd export";
  header.resize(115, ' ');
  mat_t* mat = Api().create_ver(path.c_str(), header.c_str(), MAT_FT_MAT5);
  if (mat == nullptr) throw std::runtime_error("matio cannot create " + path);
  const int written = Api().var_write(mat, root.get(), MAT_COMPRESSION_NONE);
  Api().close(mat);
  if (written != 0) throw std::runtime_error("matio could not write " + path);
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

bool MatExportAvailable() { return LoadMatio().error.empty(); }

#else

std::string FormatMatExport(const ExportTable&) {
  throw std::invalid_argument(
      "this hsd was built without matio (libmatio-dev): no .mat export; "
      "use --format m or json");
}

bool MatExportAvailable() { return false; }

#endif

}  // namespace hsd
