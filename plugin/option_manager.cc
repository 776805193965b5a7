#include "plugin/option_manager.h"

#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>

#include <boost/any.hpp>

#include "colmap_bridge/file_utils.h"

namespace wtmvs::plugin {

namespace po = boost::program_options;

OptionManager::OptionManager(std::string command)
    : command_(std::move(command)),
      desc_(std::make_unique<po::options_description>("Options")) {
  desc_->add_options()("help,h", "Print this help.")(
      "project_path", po::value<std::string>(&project_path_),
      "Read options from this .ini file (\"option = value\", \"[Section]\" blocks).");
}

bool OptionManager::Parse(int argc, char** argv) {
  try {
    po::store(po::parse_command_line(argc, argv, *desc_), vmap_);
    if (vmap_.count("help")) {
      PrintHelp(std::cout);
      return false;
    }
    if (vmap_.count("project_path")) {
      const std::string path = vmap_["project_path"].as<std::string>();
      std::ifstream file(path);
      if (!file.is_open()) throw std::invalid_argument("cannot open --project_path " + path);
      po::store(po::parse_config_file(file, *desc_), vmap_);
    }
    po::notify(vmap_);
  } catch (const po::error& e) {
    throw std::invalid_argument(std::string(e.what()) + " (see `colmap-wtmvs " + command_ +
                                " --help`)");
  }
  return true;
}

namespace {

std::string AnyToString(const boost::any& value) {
  if (const auto* v = boost::any_cast<std::string>(&value)) return *v;
  if (const auto* v = boost::any_cast<int>(&value)) return std::to_string(*v);
  if (const auto* v = boost::any_cast<bool>(&value)) return *v ? "1" : "0";
  if (const auto* v = boost::any_cast<double>(&value)) {
    std::ostringstream s;
    s.precision(17);
    s << *v;
    return s.str();
  }
  if (const auto* v = boost::any_cast<uint32_t>(&value)) return std::to_string(*v);
  return "";
}

}  // namespace

void OptionManager::Write(const std::string& path) const {
  std::map<std::string, std::map<std::string, std::string>> sections;
  for (const auto& [name, value] : vmap_) {
    if (name == "help" || name == "project_path") continue;
    const size_t dot = name.find('.');
    const std::string section = dot == std::string::npos ? "" : name.substr(0, dot);
    sections[section][dot == std::string::npos ? name : name.substr(dot + 1)] =
        AnyToString(value.value());
  }
  bridge::WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        for (const auto& [section, options] : sections) {
          if (!section.empty()) out << "[" << section << "]\n";
          for (const auto& [key, value] : options) out << key << "=" << value << "\n";
        }
      },
      /*binary=*/false);
}

void OptionManager::PrintHelp(std::ostream& out) const {
  out << "Usage: colmap-wtmvs " << command_ << " [options]\n" << *desc_ << "\n";
}

}  // namespace wtmvs::plugin
