#include "commands.h"

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cli_common.h"
#include "hsd/model/internal/text.h"
#include "interrupt.h"

namespace hsd::app {

namespace {

// The long option names of sub ("--threads"), for "did you mean".
std::vector<std::string> LongNames(const CLI::App& sub) {
  std::vector<std::string> names;
  for (const CLI::Option* o : sub.get_options()) {
    for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
  }
  return names;
}

// The first error CLI11 would find later and word less helpfully: an
// unknown subcommand, or an unknown long option of the subcommand.
std::optional<std::string> UnknownName(const CLI::App& app,
                                       const std::vector<std::string>& args,
                                       std::string* command) {
  if (args.empty() || args[0].starts_with("-")) return std::nullopt;
  std::vector<std::string> subs;
  for (const CLI::App* s : app.get_subcommands({})) {
    subs.push_back(s->get_name());
  }
  std::vector<std::string_view> views(subs.begin(), subs.end());
  const CLI::App* sub = nullptr;
  for (const CLI::App* s : app.get_subcommands({})) {
    if (s->get_name() == args[0]) sub = s;
  }
  if (sub == nullptr) {
    *command = "";
    std::string known;
    for (const std::string& s : subs) known += (known.empty() ? "" : ", ") + s;
    return "unknown command '" + args[0] + "'" +
           internal::DidYouMean(internal::ClosestName(args[0], views)) +
           "; the commands: " + known;
  }
  *command = sub->get_name();
  const std::vector<std::string> names = LongNames(*sub);
  std::vector<std::string_view> name_views(names.begin(), names.end());
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--") break;
    if (!a.starts_with("--")) continue;
    const std::string name = a.substr(0, a.find('='));
    if (name == "--help") continue;
    bool known = false;
    for (const std::string& n : names) known = known || n == name;
    if (known) continue;
    return "unknown option '" + name + "'" +
           internal::DidYouMean(internal::ClosestName(name, name_views)) +
           "; see hsd " + *command + " --help";
  }
  return std::nullopt;
}

// The subcommand CLI11 was parsing, "" for the top level.
std::string ParsedCommand(const CLI::App& app) {
  for (const CLI::App* s : app.get_subcommands()) return s->get_name();
  return "";
}

void PrintTopError(std::string_view command, std::string_view message) {
  if (command.empty()) {
    PrintToStderr("hsd: error: " + std::string(message) + "\n");
  } else {
    PrintError(command, message);
  }
}

}  // namespace

int Main(int argc, char** argv,
         void (*register_commands)(CLI::App& app, Commands* commands)) {
  InstallInterruptHandling(argc, argv);
  CLI::App app{
      "hsd: identification and tuning toolkit for hydraulic servo drives.\n"
      "Simulate the valve-cylinder drive, emulate rig logs, identify its\n"
      "friction, leakage and bulk modulus, and tune its controller.\n"
      "All files are SI unless a --column mapping says otherwise.\n"
      "Exit codes of every command: 0 ok, 1 the run failed, 2 bad input;\n"
      "3 is reserved for a calibration verdict \"not to be used\"."};
  app.set_version_flag("--version", std::string("hsd ") + HSD_VERSION);
  app.require_subcommand(1);
  app.fallthrough(false);
  Commands commands;
  register_commands(app, &commands);
  return ParseAndRun(app, commands, argc, argv);
}

int ParseAndRun(CLI::App& app, const Commands& commands, int argc,
                char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  std::string command;
  if (const auto unknown = UnknownName(app, args, &command)) {
    PrintTopError(command, *unknown);
    return kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    const std::string cmd = ParsedCommand(app);
    PrintTopError(cmd, std::string(e.what()) + "; see hsd " +
                           (cmd.empty() ? "" : cmd + " ") + "--help");
    return kExitBadInput;
  }
  for (const auto& [sub, run] : commands.entries) {
    if (sub->parsed()) return RunCommand(sub->get_name(), run);
  }
  return kExitBadInput;
}

}  // namespace hsd::app
