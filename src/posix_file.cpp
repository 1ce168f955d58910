#include "posix_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace bulgekit::posix {

namespace {

std::string kindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

}  // namespace

RegularFileRead readRegularFile(const std::filesystem::path& path, std::uint64_t max_bytes) {
  RegularFileRead read;
  const std::string prefix = "cannot read '" + path.string() + "': ";
  const auto fail = [&](std::string reason, int error_number) {
    read.error = prefix + std::move(reason);
    read.error_number = error_number;
    return read;
  };
  // O_NONBLOCK so that opening a FIFO with no writer returns at once; fstat then refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int error_number = errno;
    return fail(std::strerror(error_number), error_number);
  }
  struct stat status {};
  if (::fstat(fd, &status) != 0) {
    const int error_number = errno;
    ::close(fd);
    return fail(std::strerror(error_number), error_number);
  }
  if (!S_ISREG(status.st_mode)) {
    ::close(fd);
    const std::string kind = kindOf(status.st_mode);
    return fail(kind == "not a regular file" ? "it is not a regular file"
                                             : "it is " + kind + ", not a regular file",
                0);
  }
  if (static_cast<std::uint64_t>(status.st_size) > max_bytes) {
    ::close(fd);
    return fail("it is larger than " + std::to_string(max_bytes) + " bytes", 0);
  }
  std::string contents;
  contents.resize(static_cast<std::size_t>(status.st_size));
  std::size_t done = 0;
  while (true) {
    if (done == contents.size()) {
      // One byte more than the limit tells a file that grew while being read.
      if (contents.size() >= max_bytes) {
        char extra;
        const ssize_t n = ::read(fd, &extra, 1);
        if (n > 0) {
          ::close(fd);
          return fail("it is larger than " + std::to_string(max_bytes) + " bytes", 0);
        }
        if (n == 0) break;
        if (errno == EINTR) continue;
        const int error_number = errno;
        ::close(fd);
        return fail(std::strerror(error_number), error_number);
      }
      contents.resize(std::min<std::uint64_t>(max_bytes, contents.size() * 2 + 4096));
    }
    const ssize_t n = ::read(fd, contents.data() + done, contents.size() - done);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error_number = errno;
      ::close(fd);
      return fail(std::strerror(error_number), error_number);
    }
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  contents.resize(done);
  read.contents = std::move(contents);
  return read;
}

}  // namespace bulgekit::posix
