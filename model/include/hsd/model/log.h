// Reading rig logs: CSV files of time series of the coil voltage, piston
// position, chamber pressures and friends. Rig software names its columns
// and picks its units freely ("pos [mm]", "pA" in bar, time in ms), so the
// reader maps file columns to the toolkit's channels and converts every value
// to SI here, once; nothing downstream sees a file unit. Every problem found
// in a file is reported as "FILE:LINE: column 'NAME': what is wrong", with
// the line as an editor shows it (comment lines counted).
#ifndef HSD_MODEL_LOG_H_
#define HSD_MODEL_LOG_H_

#include <array>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hsd/model/input_error.h"
#include "hsd/model/units.h"

namespace hsd {

// The signals a log can hold. The order is the order of ChannelTable().
enum class Channel : int {
  kT,      // time [s], always required
  kU,      // coil voltage [V]
  kXp,     // piston position [m]
  kP1,     // cap-side pressure [Pa]
  kP2,     // rod-side pressure [Pa]
  kXs,     // spool displacement [m]
  kVp,     // piston velocity [m/s]
  kXref,   // position reference [m]
  kForce,  // external load force [N]
  kPs,     // supply pressure at the valve's P port [Pa]
  kCount
};

inline constexpr int kNumChannels = static_cast<int>(Channel::kCount);

constexpr int Index(Channel c) { return static_cast<int>(c); }

struct ChannelSpec {
  Channel id;
  std::string_view name;  // "x_p"; also the default column name
  QuantityKind kind;      // its default unit is SiUnit(kind)
  std::string_view description;
};

// Every channel, in Channel order.
std::span<const ChannelSpec> ChannelTable();
const ChannelSpec& Spec(Channel c);
// By name ("x_p"); std::nullopt when no channel has this name.
std::optional<Channel> FindChannel(std::string_view name);

// Which file column feeds each channel, and in which unit the column is
// written. Unmapped channels read the column named like the channel, in SI.
class ColumnMap {
 public:
  ColumnMap();

  // Adds one mapping "CHANNEL=COLUMN[:UNIT[:MODIFIERS]]" (for example
  // "x_p=pos:mm") or "CHANNEL=:UNIT" (keep the column name, change the
  // unit). The unit is split off at the last ':' (the one before the
  // modifiers when the last part holds an '='), so a column whose name holds
  // a ':' must be given with a unit. MODIFIERS is a ','-separated list of
  //   offset=X, scale=Y   the file value v reads as v * Y + X, in UNIT (a
  //                       sensor zero or gain corrected);
  //   full_scale=Z        for the unit "%": 100 % is Z in the channel's SI
  //                       unit; for "mA" (channel u only): the current
  //                       range's ends are -Z and +Z volts;
  //   min=A, max=B        for "mA": the current range [mA], e.g. 4 and 20.
  // Throws std::invalid_argument, naming the mapping, for a missing '=', an
  // unknown channel (with a suggestion), an empty column or unit, an unknown
  // unit or one of the wrong kind, a bad or missing modifier, a channel
  // mapped twice and a column given to two channels.
  void Add(std::string_view mapping);
  // Add() for each mapping, in order.
  static ColumnMap Parse(std::span<const std::string> mappings);

  const std::string& column(Channel c) const {
    return entries_[Index(c)].column;
  }
  const Unit& unit(Channel c) const { return entries_[Index(c)].unit; }
  // Has Add() named a column for this channel?
  bool column_given(Channel c) const { return entries_[Index(c)].column_given; }
  // Has Add() given a unit for this channel?
  bool unit_given(Channel c) const { return entries_[Index(c)].unit_given; }
  // The file value v of c reads as v * scale + offset in unit(c).
  double scale(Channel c) const { return entries_[Index(c)].scale; }
  double offset(Channel c) const { return entries_[Index(c)].offset; }
  // Sets the unit of a channel whose mapping gives none (a units row).
  void SetUnit(Channel c, const Unit& unit) { entries_[Index(c)].unit = unit; }
  // The Add() text of c, "" for the default.
  const std::string& mapping(Channel c) const {
    return entries_[Index(c)].mapping;
  }

  // A channel left on its default column loses that column to a channel
  // mapped to it explicitly ("x_p=x_s" reads the file's x_s as the piston
  // position, so the spool channel is not read). Returns the channel that
  // took c's column, or std::nullopt.
  std::optional<Channel> ShadowedBy(Channel c) const;

 private:
  struct Entry {
    std::string column;
    Unit unit;
    bool column_given = false;
    bool unit_given = false;
    double scale = 1.0;
    double offset = 0.0;
    std::string mapping;  // the Add() text, "" for the default
  };
  std::array<Entry, kNumChannels> entries_;
};

// How to read a log.
struct LogReadOptions {
  // File column and unit of every channel.
  ColumnMap columns;

  // Field separator: ',', ';', '\t' or ' ' (runs of spaces and tabs, as
  // whitespace-separated text files are written); 0 picks the most frequent
  // of ',', ';' and tab in the header line, or ' ' when it has none of them
  // but spaces. With ';', '\t' and ' ' a decimal comma ("1,5") is accepted.
  // Quoted fields of a whitespace-separated file must not hold spaces.
  char separator = 0;

  // Lines (comments and blank lines included) before the header that are
  // not part of the table, as acquisition software writes a title, a date
  // and settings first; -1 detects them: the header is the first line whose
  // number of fields the next lines repeat, when every line before it has
  // fewer fields.
  int skip_lines = -1;

  // Channels whose column must be in the file; the other channels are read
  // when their column is there. The time is required whether listed or not.
  // Tools that only need the inputs (simulate) ask for {kT, kU}.
  std::vector<Channel> required_channels = {
      Channel::kT, Channel::kU, Channel::kXp, Channel::kP1, Channel::kP2};

  // Rig logs have gaps where a sensor dropped out. When true, a row with an
  // empty or non-finite value in a required channel is skipped and counted
  // in Log::num_dropped, and such a value in another channel is stored as
  // NaN; when false, either is an error naming the line.
  bool drop_missing = false;

  // Rows whose time lies outside [window_start, window_end] are not read
  // [s], after the time is re-based (see ReadLog); they are counted in
  // Log::num_outside.
  double window_start = -std::numeric_limits<double>::infinity();
  double window_end = std::numeric_limits<double>::infinity();
  // Intervals [t0, t1] of rows not read [s], e.g. a bad stretch; the rows
  // around one are a gap, so no shooting segment spans it.
  std::vector<std::pair<double, double>> exclude;

  // Most data rows read [-]. A longer log is an error, not an unbounded
  // allocation: the values take 8 bytes per present channel and row plus 4
  // bytes for the row's line number, about 220 MB for 5 million rows of the
  // five required channels (83 minutes at 1 kHz).
  long max_rows = 5'000'000;

  // False, with the reason in *error, for a separator other than the ones
  // above, an out-of-range channel, skip_lines < -1, an empty window or
  // exclusion, or max_rows < 1.
  bool IsValid(std::string* error) const;
};

// One channel of a log.
struct LogChannel {
  bool present = false;        // was its column in the file?
  std::string column;          // the column it was read from
  Unit unit;                   // the unit that column is written in
  std::vector<double> values;  // SI, one per row
};

// The contents of a log file, in SI.
struct Log {
  std::string path;
  char separator = ',';    // as detected or given
  int header_line = 0;     // 1-based line of the column names
  int num_rows = 0;        // rows read (dropped rows not counted)
  int num_dropped = 0;     // rows skipped by drop_missing
  int num_outside = 0;     // rows outside the window or in an exclusion
  int preamble_lines = 0;  // lines before the header, skipped
  int units_line = 0;      // 1-based line of the units row, 0 when none
  // The time column held timestamps ("2026-12-01 10:00:00.001", ISO 8601)
  // or epoch values (1e8 or more in its unit), re-based so that the first
  // row is at t = 0; time_origin is the first row's text.
  bool time_rebased = false;
  std::string time_origin;
  // 1-based file line of each row, for messages about a row found later.
  std::vector<int> lines;
  std::array<LogChannel, kNumChannels> channels;

  bool has(Channel c) const { return channels[Index(c)].present; }
  // The SI values of c; throws std::out_of_range when c is not in the log.
  const std::vector<double>& get(Channel c) const;
  const LogChannel& channel(Channel c) const { return channels[Index(c)]; }
};

// A problem with a log file. what() is "FILE:LINE: column 'NAME': REASON",
// without the line when the problem has none (the file cannot be opened) and
// without the column when it concerns no single column.
class LogError : public InputError {
 public:
  LogError(std::string path, int line, std::string column, std::string reason);

  const std::string& path() const { return path_; }
  int line() const { return line_; }  // 0 when none
  const std::string& column() const { return column_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string path_;
  int line_;
  std::string column_;
  std::string reason_;
};

// Reads a log. Lines starting with '#' and blank lines are skipped wherever
// they are; the first other line holds the column names, which may be
// quoted with '"'. Columns that feed no channel are ignored. Every value of a
// channel's column must be a finite number (see drop_missing), and the time
// must increase strictly. Throws std::invalid_argument for invalid options
// and LogError for everything wrong with the file.
Log ReadLog(const std::string& path, const LogReadOptions& options = {});

}  // namespace hsd

#endif  // HSD_MODEL_LOG_H_
