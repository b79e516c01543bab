#include "raw_pty.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace rheovane::sim::instruments {

RawPty open_raw_pty(const std::string& who) {
  RawPty p;
  p.master = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p.master < 0 || ::grantpt(p.master) != 0 || ::unlockpt(p.master) != 0) {
    throw std::runtime_error(who + ": cannot create a pseudo-terminal: " + std::strerror(errno));
  }
  char name[128] = {};
  if (::ptsname_r(p.master, name, sizeof name) != 0) throw std::runtime_error(who + ": ptsname failed");
  p.slave_path = name;
  p.slave_keepalive = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p.slave_keepalive >= 0) {
    termios t{};
    ::tcgetattr(p.slave_keepalive, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(p.slave_keepalive, TCSANOW, &t);
  }
  ::fcntl(p.master, F_SETFL, ::fcntl(p.master, F_GETFL) | O_NONBLOCK);
  return p;
}

}  // namespace rheovane::sim::instruments
