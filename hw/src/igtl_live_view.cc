#include "atc/hw/igtl_live_view.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string_view>

#include <sys/socket.h>

#include "atc/common/error.h"
#include "atc/control/modes.h"
#include "atc/control/position_controller.h"
#include "atc/hw/tracking/igtl_codec.h"
#include "atc/pipeline/atc_pipeline.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <openigtlink/igtlPolyDataMessage.h>
#include <poll.h>
#include <unistd.h>

namespace atc::hw {
namespace igtl_wire = openigtlink;

// One connected viewer: its socket and what is still to be written to it.
struct IgtlLiveView::Client {
  int fd{-1};
  std::vector<std::uint8_t> pending;
};

namespace {

// OpenIGTLink STATUS codes (protocol document status.md).
constexpr std::uint16_t kStatusOk = 1;
constexpr std::uint16_t kStatusNotReady = 13;
constexpr std::uint16_t kStatusDisabled = 15;
constexpr std::uint16_t kMibUsAscii = 3;  // STRING's encoding field (IANA MIBenum).

void PutU16(std::vector<std::uint8_t>* out, std::uint16_t v) {
  out->push_back(static_cast<std::uint8_t>(v >> 8));
  out->push_back(static_cast<std::uint8_t>(v & 0xFF));
}
void PutU64(std::vector<std::uint8_t>* out, std::uint64_t v) {
  for (int b = 7; b >= 0; --b) out->push_back(static_cast<std::uint8_t>((v >> (8 * b)) & 0xFF));
}
void PutF32(std::vector<std::uint8_t>* out, double v) {
  const auto bits = std::bit_cast<std::uint32_t>(static_cast<float>(v));
  for (int b = 3; b >= 0; --b) out->push_back(static_cast<std::uint8_t>((bits >> (8 * b)) & 0xFF));
}

void Append(std::vector<std::uint8_t>* out, std::string_view type, std::string_view device,
            std::uint64_t stamp, const std::vector<std::uint8_t>& content) {
  igtl_wire::OutgoingMessage m;
  m.type = type;
  m.device_name = device;
  m.timestamp = stamp;
  m.content = content;
  const std::vector<std::uint8_t> bytes = igtl_wire::EncodeMessage(m);
  out->insert(out->end(), bytes.begin(), bytes.end());
}

// TRANSFORM content: the rotation's columns then the translation, float32
// big-endian. A position is an identity rotation with a translation.
std::vector<std::uint8_t> TranslationContent(const double p[3]) {
  std::vector<std::uint8_t> c;
  c.reserve(igtl_wire::kTransformSize);
  for (int col = 0; col < 3; ++col) {
    for (int row = 0; row < 3; ++row) PutF32(&c, row == col ? 1.0 : 0.0);
  }
  for (int i = 0; i < 3; ++i) PutF32(&c, p[i]);
  return c;
}

std::vector<std::uint8_t> StringContent(std::string_view text) {
  std::vector<std::uint8_t> c;
  PutU16(&c, kMibUsAscii);
  PutU16(&c, static_cast<std::uint16_t>(std::min<std::size_t>(text.size(), 0xFFFF)));
  c.insert(c.end(), text.begin(), text.begin() + std::min<std::size_t>(text.size(), 0xFFFF));
  return c;
}

// STATUS content: code, subcode, a 20-byte error name, a NUL-terminated text.
std::vector<std::uint8_t> StatusContent(std::uint16_t code, std::string_view name,
                                        std::string_view text) {
  std::vector<std::uint8_t> c;
  PutU16(&c, code);
  PutU64(&c, 0);
  for (std::size_t i = 0; i < 20; ++i)
    c.push_back(i < name.size() ? static_cast<std::uint8_t>(name[i]) : 0);
  c.insert(c.end(), text.begin(), text.end());
  c.push_back(0);
  return c;
}

// The mesh as POLYDATA, packed by libOpenIGTLink itself so that Slicer's
// reader and ours agree on the layout of the points and polygon cells.
std::vector<std::uint8_t> PolyDataMessage(const geometry::TriangleMesh& mesh,
                                          const std::string& device) {
  igtl::PolyDataMessage::Pointer msg = igtl::PolyDataMessage::New();
  msg->SetDeviceName(device.c_str());
  igtl::PolyDataPointArray::Pointer points = igtl::PolyDataPointArray::New();
  for (const Eigen::Vector3d& v : mesh.vertices) {
    points->AddPoint(static_cast<igtlFloat32>(v.x()), static_cast<igtlFloat32>(v.y()),
                     static_cast<igtlFloat32>(v.z()));
  }
  igtl::PolyDataCellArray::Pointer polygons = igtl::PolyDataCellArray::New();
  for (const auto& f : mesh.faces) {
    igtlUint32 cell[3] = {static_cast<igtlUint32>(f[0]), static_cast<igtlUint32>(f[1]),
                          static_cast<igtlUint32>(f[2])};
    polygons->AddCell(3, cell);
  }
  msg->SetPoints(points);
  msg->SetPolygons(polygons);
  msg->Pack();
  const auto* bytes = static_cast<const std::uint8_t*>(msg->GetPackPointer());
  return {bytes, bytes + msg->GetPackSize()};
}

std::uint64_t NowStamp() {
  const double s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return igtl_wire::SecondsToTimestamp(s);
}

}  // namespace

void LiveViewOptions::Validate() const {
  ATC_THROW_UNLESS(port >= 0 && port <= 65535,
                   "LiveViewOptions: port = " << port << " must be in [0, 65535]");
  in_addr addr{};
  ATC_THROW_UNLESS(
      ::inet_pton(AF_INET, bind_address.c_str(), &addr) == 1,
      "LiveViewOptions: bind_address = '" << bind_address << "' is not an IPv4 address");
  ATC_THROW_UNLESS(std::isfinite(rate_hz) && rate_hz > 0.0 && rate_hz <= 1000.0,
                   "LiveViewOptions: rate_hz = " << rate_hz << " must be in (0, 1000]");
  for (const auto& [field, name] :
       {std::pair<const char*, const std::string*>{"home_device", &home_device},
        {"target_device", &target_device},
        {"text_device", &text_device},
        {"status_device", &status_device},
        {"mesh_device", &mesh_device}}) {
    // Room for "_<k>" after the mesh device's name when there are several.
    const std::size_t limit =
        name == &mesh_device ? igtl_wire::kDeviceNameSize - 4 : igtl_wire::kDeviceNameSize;
    ATC_THROW_UNLESS(!name->empty() && name->size() <= limit,
                     "LiveViewOptions: " << field << " = '" << *name << "' must have 1 to " << limit
                                         << " characters");
  }
  ATC_THROW_UNLESS(max_pending_bytes >= 4096, "LiveViewOptions: max_pending_bytes = "
                                                  << max_pending_bytes << " must be >= 4096");
}

std::string LiveViewOptions::Summary() const {
  std::ostringstream s;
  s << "OpenIGTLink live view on " << bind_address << ":" << port << " at " << rate_hz
    << " Hz (TRANSFORM " << home_device << ", " << target_device << "; STRING " << text_device
    << "; STATUS " << status_device << "; POLYDATA " << mesh_device << ")";
  return s.str();
}

IgtlLiveView::IgtlLiveView(const LiveViewOptions& options,
                           std::vector<geometry::TriangleMesh> meshes)
    : options_(options) {
  options_.Validate();
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const std::string name =
        meshes.size() == 1 ? options_.mesh_device : options_.mesh_device + "_" + std::to_string(k);
    const std::vector<std::uint8_t> m = PolyDataMessage(meshes[k], name);
    mesh_messages_.insert(mesh_messages_.end(), m.begin(), m.end());
  }
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  ATC_THROW_UNLESS(listen_fd_ >= 0, "live view: socket(): " << std::strerror(errno));
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(options_.port));
  ::inet_pton(AF_INET, options_.bind_address.c_str(), &addr.sin_addr);
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(listen_fd_, 4) != 0) {
    const int e = errno;
    ::close(listen_fd_);
    ATC_THROW_UNLESS(false, "live view: cannot listen on "
                                << options_.bind_address << ":" << options_.port << ": "
                                << std::strerror(e)
                                << " (another viewer server on that port? choose "
                                   "another with --slicer-port)");
  }
  socklen_t len = sizeof(addr);
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  thread_ = std::thread([this] { Serve(); });
}

IgtlLiveView::~IgtlLiveView() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

std::string IgtlLiveView::Describe() const {
  std::ostringstream s;
  s << "Slicer live view on " << options_.bind_address << ":" << port_;
  return s.str();
}

std::vector<std::uint8_t> IgtlLiveView::UpdateMessages(const pipeline::TelemetryRecord& r) const {
  const std::uint64_t stamp = NowStamp();
  std::vector<std::uint8_t> out;
  Append(&out, "TRANSFORM", options_.home_device, stamp, TranslationContent(r.home_K));
  Append(&out, "TRANSFORM", options_.target_device, stamp, TranslationContent(r.target_K));
  const auto cause = static_cast<pipeline::SafeCause>(r.safe_cause);
  const char* cause_name = pipeline::ToString(cause);
  char text[256];
  std::snprintf(text, sizeof(text), "mode=%s rpm=%.0f powered=%d bc=%s safe=%s margin_mm=%.3f",
                std::string(control::ToString(static_cast<control::Mode>(r.mode))).c_str(),
                r.spindle_rpm, static_cast<int>(r.powered),
                control::ToString(static_cast<control::ControlStatus>(r.bc_status)), cause_name,
                r.margin_mm);
  Append(&out, "STRING", options_.text_device, stamp, StringContent(text));
  const std::uint16_t code = cause == pipeline::SafeCause::kNone         ? kStatusOk
                             : cause == pipeline::SafeCause::kNotStarted ? kStatusNotReady
                                                                         : kStatusDisabled;
  Append(&out, "STATUS", options_.status_device, stamp,
         StatusContent(code, cause_name, code == kStatusOk ? "operating" : "safe state"));
  return out;
}

void IgtlLiveView::Accept(std::vector<Client>* clients) {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    clients->push_back({fd, mesh_messages_});  // The meshes once, first.
  }
}

void IgtlLiveView::Serve() {
  std::vector<Client> clients;
  const auto period = std::chrono::duration<double>(1.0 / options_.rate_hz);
  auto next = std::chrono::steady_clock::now();
  pipeline::TelemetryRecord record{};
  while (!stop_.load()) {
    Accept(&clients);
    const auto now = std::chrono::steady_clock::now();
    if (now >= next) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      if (next < now) next = now;  // Do not catch up after a stall.
      if (!clients.empty() && latest_.Load(&record)) {
        const std::vector<std::uint8_t> update = UpdateMessages(record);
        for (Client& c : clients) c.pending.insert(c.pending.end(), update.begin(), update.end());
        updates_sent_.fetch_add(1);
      }
    }
    for (Client& c : clients) {
      while (!c.pending.empty()) {
        const ssize_t n =
            ::send(c.fd, c.pending.data(), c.pending.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
        if (n <= 0) {
          if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
            ::close(c.fd);
            c.fd = -1;
          }
          break;
        }
        c.pending.erase(c.pending.begin(), c.pending.begin() + n);
      }
      // A viewer that reads slower than we send is dropped, not waited for.
      if (c.fd >= 0 && c.pending.size() > options_.max_pending_bytes + mesh_messages_.size()) {
        ::close(c.fd);
        c.fd = -1;
        clients_dropped_.fetch_add(1);
      }
      // Clients send nothing we need (Slicer may send GET_ or STT_ requests);
      // read and discard, and notice a closed connection.
      char sink[1024];
      while (c.fd >= 0) {
        const ssize_t n = ::recv(c.fd, sink, sizeof(sink), MSG_DONTWAIT);
        if (n > 0) continue;
        if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
          ::close(c.fd);
          c.fd = -1;
        }
        break;
      }
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
    clients_.store(clients.size());
    pollfd p{listen_fd_, POLLIN, 0};
    ::poll(&p, 1, 5);
  }
  for (Client& c : clients) ::close(c.fd);
  clients_.store(0);
}

}  // namespace atc::hw
