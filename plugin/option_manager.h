// Command-line and .ini options in COLMAP's style (Boost.Program_options):
// --workspace_path DIR, --Section.option_name VALUE, and --project_path FILE
// with "option = value" lines and "[Section]" blocks. The command line wins
// over the project file. Defaults are the values the bound variables hold when
// they are registered; --help prints every option with its default.
#pragma once

#include <memory>
#include <ostream>
#include <string>

#include <boost/program_options.hpp>

namespace wtmvs::plugin {

class OptionManager {
 public:
  explicit OptionManager(std::string command);

  template <typename T>
  void AddRequiredOption(const std::string& name, T* value, const std::string& help) {
    desc_->add_options()(name.c_str(), boost::program_options::value<T>(value)->required(),
                         help.c_str());
  }

  template <typename T>
  void AddDefaultOption(const std::string& name, T* value, const std::string& help) {
    desc_->add_options()(name.c_str(), boost::program_options::value<T>(value)->default_value(*value),
                         help.c_str());
  }

  // Parses; returns false if --help was printed (the command then exits 0).
  // Throws std::invalid_argument with a readable message on bad options.
  bool Parse(int argc, char** argv);

  // Writes every option with its current value as an .ini file.
  void Write(const std::string& path) const;

  void PrintHelp(std::ostream& out) const;

 private:
  std::string command_;
  std::unique_ptr<boost::program_options::options_description> desc_;
  std::string project_path_;
  boost::program_options::variables_map vmap_;
};

}  // namespace wtmvs::plugin
