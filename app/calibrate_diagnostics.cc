// hsd calibrate's block of mismatch findings (docs/model.md section 5): what
// the residuals of the training fit and of the calibrated set on the
// validation log say the model lacks, with the parameter or channel to add.
#include <sstream>
#include <string>

#include "calibrate.h"
#include "hsd/identify/diagnostics.h"
#include "hsd/model/param_file.h"

namespace hsd::app::calibrate {
namespace {

void Block(std::ostringstream& os, const std::string& what,
           const MismatchDiagnostics& d) {
  os << "  " << what << ": ";
  if (!d.ok) {
    os << "not diagnosed (" << d.message << ")\n";
    return;
  }
  if (d.findings.empty()) {
    os << "no significant residual structure\n";
    return;
  }
  os << d.findings.size() << (d.findings.size() == 1 ? " finding" : " findings")
     << "\n";
  for (const Finding& f : d.findings) os << "    " << f.Message() << "\n";
}

}  // namespace

std::string Calibration::DiagnosticsText() const {
  std::ostringstream os;
  const MismatchDiagnostics& fit = identify_.diagnostics;
  os << "\nmismatch diagnostics (family-wise level "
     << FormatNumber(100 * identify_options_.diagnostics.family_level)
     << " %):\n";
  Block(os, "fit on " + data_, fit);
  if (compare_.runs.size() == 2 && compare_.runs[1][1].ok) {
    Block(os, "calibrated on " + c_.validate + " (segments)",
          compare_.runs[1][1].diagnostics);
  }
  return os.str();
}

}  // namespace hsd::app::calibrate
