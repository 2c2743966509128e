// Flat exports of a parameter file, its calibration and a gains file for
// tools without a TOML reader (hsd export, the Python module): JSON for
// json.load and MATLAB's jsondecode, CSV for pandas, a MATLAB script
// that builds one struct and a MAT-file holding it. The values read back
// bit for bit (the shortest such text; doubles in the MAT-file); the
// covariance of the fitted parameters is std_i std_j rho_ij,
// from the calibrated file's [identification] table (std) and identify's
// report.json (the correlation), when given.
#ifndef HSD_CONTROLLER_EXPORT_H_
#define HSD_CONTROLLER_EXPORT_H_

#include <string>
#include <vector>

namespace hsd {

struct ExportValue {
  std::string key;   // TOML key ("cylinder.piston_area", "controller.a1")
  std::string unit;  // SI unit, "-" for dimensionless
  double value = 0;
  double std = 0;  // standard deviation of a fitted value; NaN otherwise
};

struct ExportTable {
  std::vector<ExportValue> params;  // every parameter, table order
  std::vector<ExportValue> gains;   // of the gains file, when given
  // The fitted keys, in the order of the matrices' rows and columns.
  std::vector<std::string> fitted;
  // Empty when no report was given.
  std::vector<std::vector<double>> correlation, covariance;
};

// Reads the parameter file, the gains file of the controller family
// named controller ("" = none) and identify's report.json ("" = none). Throws
// ParamFileError / std::invalid_argument naming the file for a file that cannot
// be read or whose fitted keys disagree with the report's.
ExportTable ReadExportTable(const std::string& params_path,
                            const std::string& gains_path,
                            const std::string& controller,
                            const std::string& report_path);

// "json", "csv", "m" or "mat" (the bytes of FormatMatExport); throws
// std::invalid_argument for another format.
std::string FormatExport(const ExportTable& table, const std::string& format);

// A MATLAB Level 5 MAT-file (load, scipy.io.loadmat) holding the struct hsd
// of the m export: params, units, std, gains, fitted, correlation,
// covariance, the fields of the json export (NaN where it writes null), as
// bytes. Throws std::invalid_argument when the build has no matio
// (MatExportAvailable() false).
std::string FormatMatExport(const ExportTable& table);
bool MatExportAvailable();

// The MATLAB name of a key: "cylinder.piston_area" -> "cylinder_piston_area".
std::string MatlabName(const std::string& key);

}  // namespace hsd

#endif  // HSD_CONTROLLER_EXPORT_H_
