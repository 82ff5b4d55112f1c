#pragma once
/// @file
/// The files of one mars-identify run, written together or not at all: every file is
/// staged in a temporary file or directory beside its target and renamed into place only when
/// all of them are complete. On failure nothing is left behind and earlier results stay as they
/// were.

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "flight_log.hpp"

namespace mars::identify {

class OutputSet {
 public:
  /// A single file (the coefficient file).
  void file(std::filesystem::path target, std::string content);
  /// A directory holding the given files (the report); an existing one is replaced whole.
  void directory(std::filesystem::path target, std::vector<std::pair<std::string, std::string>> files);
  /// Runs on the staged directories before they are committed, to add files (the plot); its
  /// argument is the staged path of each directory, in the order given.
  void beforeCommit(std::function<void(const std::vector<std::filesystem::path>&)> hook) { hook_ = std::move(hook); }
  /// Stages, runs the hook and commits. Errors name the path that could not be written.
  Error commit();

 private:
  struct Item {
    std::filesystem::path target;
    bool isDirectory{false};
    std::string content;                                     // a file's
    std::vector<std::pair<std::string, std::string>> files;  // a directory's
    std::filesystem::path staged, backup;
  };
  std::vector<Item> items_;
  std::function<void(const std::vector<std::filesystem::path>&)> hook_;
};

}  // namespace mars::identify
