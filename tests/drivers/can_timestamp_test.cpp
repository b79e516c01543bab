// Kernel receive stamps on the CAN stand-in: a frame that waited in the socket buffer is
// stamped when the kernel took it in, not when the driver got round to reading it.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "rheovane/drivers/can_transport.hpp"
#include "rheovane/drivers/deadline.hpp"
#include "rheovane/protocols/canopen.hpp"

using namespace rheovane;

TEST(CanTimestamps, DatagramStandInReportsHowLongTheFrameWaited) {
  // The "bus": a loopback UDP socket on an ephemeral port.
  const int bus = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(bus, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(bus, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ASSERT_EQ(::getsockname(bus, reinterpret_cast<sockaddr*>(&addr), &len), 0);

  drivers::DatagramCanTransport transport("127.0.0.1", ntohs(addr.sin_port));
  ASSERT_TRUE(transport.open().ok());
  protocols::canopen::CanFrame hello{};
  hello.id = 0x000;
  hello.dlc = 2;
  ASSERT_EQ(transport.send(hello, drivers::deadline_in(std::chrono::milliseconds(500))), hal::Status::ok);

  // Learn the transport's address from its frame, then answer it.
  std::array<std::uint8_t, 64> buf{};
  sockaddr_in peer{};
  socklen_t plen = sizeof peer;
  ASSERT_GT(::recvfrom(bus, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&peer), &plen), 0);
  protocols::canopen::CanFrame pdo{};
  pdo.id = 0x181;
  pdo.dlc = 4;
  const auto wire = protocols::canopen::to_wire(pdo);
  // On a loaded machine loopback delivery itself can be deferred, so the frame may reach the
  // socket late now and then; a transport that ignores kernel stamps reports 0 every time.
  double best_age = 0.0;
  for (int attempt = 0; attempt < 3 && best_age <= 0.15; ++attempt) {
    ASSERT_EQ(::sendto(bus, wire.data(), wire.size(), 0, reinterpret_cast<sockaddr*>(&peer), plen),
              static_cast<ssize_t>(wire.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the driver is busy elsewhere
    protocols::canopen::CanFrame got{};
    ASSERT_EQ(transport.receive(got, drivers::deadline_in(std::chrono::milliseconds(500))), hal::Status::ok);
    EXPECT_EQ(got.id, 0x181u);
    EXPECT_LT(transport.last_receive_age_s(), 2.0);
    best_age = std::max(best_age, transport.last_receive_age_s());
  }
  EXPECT_GT(best_age, 0.15) << "the frame waited 200 ms in the socket buffer";
  ::close(bus);
}
