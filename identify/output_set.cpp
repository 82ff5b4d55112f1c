#include "output_set.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <system_error>

namespace mars::identify {

namespace fs = std::filesystem;

namespace {

/// Permissions a new file or directory would get from open/mkdir: mode less the umask
/// (mkstemp and mkdtemp make them private).
fs::perms usual(unsigned mode) {
  const mode_t mask = ::umask(0);
  ::umask(mask);
  return fs::perms(mode & ~unsigned(mask));
}

/// A unique name beside target: "<dir>/.<name>.<tag>XXXXXX" as a mkstemp/mkdtemp template.
std::string besideTemplate(const fs::path& target, const char* tag) {
  return (target.parent_path() / ("." + target.filename().string() + "." + tag + "XXXXXX")).string();
}

Error writeFd(int fd, const std::string& text, const std::string& what) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n <= 0) return {"cannot write " + what};
    done += std::size_t(n);
  }
  if (::fsync(fd) != 0) return {"cannot write " + what};
  return {};
}

Error writeNewFile(const fs::path& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) return {"cannot create " + path.string()};
  Error e = writeFd(fd, text, path.string());
  if (::close(fd) != 0 && !e) e = {"cannot write " + path.string()};
  return e;
}

/// Creates the missing parents of target; remembers them so that a failure removes them again.
Error makeParents(const fs::path& target, std::vector<fs::path>& created) {
  fs::path parent = target.parent_path();
  if (parent.empty()) return {};
  std::vector<fs::path> missing;
  std::error_code ec;
  for (fs::path p = parent; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (!fs::create_directory(*it, ec) && ec)
      return {"cannot create the directory " + it->string() + ": " + ec.message()};
    created.push_back(*it);
  }
  if (!fs::is_directory(parent, ec)) return {"cannot write into " + parent.string() + ": not a directory"};
  return {};
}

}  // namespace

void OutputSet::file(fs::path target, std::string content) {
  Item it;
  it.target = std::move(target);
  it.content = std::move(content);
  items_.push_back(std::move(it));
}

void OutputSet::directory(fs::path target, std::vector<std::pair<std::string, std::string>> files) {
  Item it;
  it.target = std::move(target);
  it.isDirectory = true;
  it.files = std::move(files);
  items_.push_back(std::move(it));
}

Error OutputSet::commit() {
  std::vector<fs::path> createdParents;
  std::error_code ec;
  auto cleanup = [&]() {
    for (auto& it : items_) {
      if (!it.staged.empty()) fs::remove_all(it.staged, ec);
      it.staged.clear();
    }
    for (auto p = createdParents.rbegin(); p != createdParents.rend(); ++p) fs::remove(*p, ec);  // only if empty
  };
  // 1. check the targets and stage every item beside its target
  for (auto& it : items_) {
    Error e;
    if (it.target.filename().empty())
      e = {"output path " + it.target.string() + " names no file"};
    else if (!it.isDirectory && fs::is_directory(it.target, ec))
      e = {"cannot write " + it.target.string() + ": it is a directory"};
    else if (it.isDirectory && fs::exists(it.target, ec) && !fs::is_directory(it.target, ec))
      e = {"cannot write the directory " + it.target.string() + ": a file of that name exists"};
    if (!e) e = makeParents(it.target, createdParents);
    if (!e) {
      std::string tmpl = besideTemplate(it.target, "tmp");
      if (it.isDirectory) {
        if (!::mkdtemp(tmpl.data()))
          e = {"cannot create a directory beside " + it.target.string()};
        else {
          it.staged = tmpl;
          fs::permissions(it.staged, usual(0777), ec);
          for (const auto& [name, text] : it.files)
            if ((e = writeNewFile(it.staged / name, text))) break;
        }
      } else {
        const int fd = ::mkstemp(tmpl.data());
        if (fd < 0)
          e = {"cannot create a file beside " + it.target.string()};
        else {
          it.staged = tmpl;
          e = writeFd(fd, it.content, it.target.string());
          if (::close(fd) != 0 && !e) e = {"cannot write " + it.target.string()};
          if (!e) fs::permissions(it.staged, usual(0666), ec);
        }
      }
    }
    if (e) {
      cleanup();
      return e;
    }
  }
  if (hook_) {
    std::vector<fs::path> dirs;
    for (const auto& it : items_)
      if (it.isDirectory) dirs.push_back(it.staged);
    hook_(dirs);
  }
  // 2. commit: an existing directory moves aside first (rename cannot replace a non-empty one)
  std::size_t done = 0;
  Error e;
  for (; done < items_.size() && !e; ++done) {
    Item& it = items_[done];
    if (it.isDirectory && fs::exists(it.target, ec)) {
      std::string tmpl = besideTemplate(it.target, "old");
      if (!::mkdtemp(tmpl.data())) {
        e = {"cannot replace " + it.target.string()};
        break;
      }
      fs::remove(tmpl, ec);
      fs::rename(it.target, tmpl, ec);
      if (ec) {
        e = {"cannot replace " + it.target.string() + ": " + ec.message()};
        break;
      }
      it.backup = tmpl;
    }
    if (!it.isDirectory && fs::exists(it.target, ec)) {  // a hard link keeps the old file for a rollback
      std::string tmpl = besideTemplate(it.target, "old");
      const int fd = ::mkstemp(tmpl.data());
      if (fd >= 0) ::close(fd), fs::remove(tmpl, ec);
      fs::create_hard_link(it.target, tmpl, ec);
      if (fd < 0 || ec) {
        e = {"cannot replace " + it.target.string()};
        break;
      }
      it.backup = tmpl;
    }
    fs::rename(it.staged, it.target, ec);
    if (ec) {
      e = {"cannot write " + it.target.string() + ": " + ec.message()};
      if (it.backup.empty()) break;
      if (it.isDirectory)
        fs::rename(it.backup, it.target, ec);
      else
        fs::remove(it.backup, ec);  // the target was never replaced
      it.backup.clear();
      break;
    }
    it.staged.clear();
  }
  if (e) {  // roll back what was committed: directories get their old contents back
    for (std::size_t k = 0; k < done; ++k) {
      Item& it = items_[k];
      if (it.isDirectory) fs::remove_all(it.target, ec);
      if (!it.backup.empty())
        fs::rename(it.backup, it.target, ec);
      else if (!it.isDirectory)
        fs::remove(it.target, ec);
    }
    cleanup();
    return e;
  }
  for (auto& it : items_)
    if (!it.backup.empty()) fs::remove_all(it.backup, ec);
  return {};
}

}  // namespace mars::identify
