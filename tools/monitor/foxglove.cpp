// `foxglove`: a Foxglove WebSocket server (protocol foxglove.websocket.v1) for a running system,
// so that Foxglove (or any client of the protocol) watches it live. Every Tandem topic that a
// writer announces in DDS discovery becomes a channel (encoding `cdr`, schema encoding `omgidl`
// with the project's IDL, the type's scoped name); a subscribed client gets each sample's CDR
// bytes as they came off the wire, in binary Message Data frames. Two derived channels, JSON
// encoded, for the 3D panel: /tf (foxglove.FrameTransforms) and /scene (foxglove.SceneUpdate),
// at 20 Hz (tandem/scene/scene.hpp). Capabilities: `time` (a Time frame every 100 ms, the wall clock) and
// `clientPublish`: a client's geometry_msgs/msg/Twist (Foxglove's Teleop panel) or
// tandem::HumanForceCmd, JSON encoded, becomes a live push on tandem/human_force_cmd.
// docs/monitoring.md, "Foxglove".
//
// One thread (the io_context's) owns the sockets, the channels and the subscriptions; the
// middleware's threads only post the samples to it. A client that does not keep up loses its
// oldest queued frames, which are counted and reported to it in a warning status.
// Boost 1.74 asio uses std::exchange without including <utility> (fixed upstream in 1.75).
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <unistd.h>

#include "monitor.hpp"
#include "tandem/config/config.hpp"
#include "tandem/record/mcap.hpp"
#include "tandem/scene/scene.hpp"
#include "tandem/runtime/topics.hpp"

namespace tandem::monitor {

namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr std::size_t kMaxQueuedFrames = 20000;   // per client, about 2 s of every topic at 1 kHz
enum Level { kInfo = 0, kWarning = 1, kError = 2 };

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Channel {
  uint32_t id;
  std::string topic, type;
  std::shared_ptr<void> reader;   // keeps the bus reader (and its callback) alive
  bool derived = false;           // /tf, /scene: JSON the bridge builds
};

// The derived channels' ids; the DDS topics' follow.
constexpr uint32_t kTransformsChannel = 1, kSceneChannel = 2;

// A channel a client advertised for publishing (clientPublish).
struct ClientChannel {
  std::string topic, encoding, schema_name;
};

class Server;

class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(tcp::socket socket, Server& server) : ws_(std::move(socket)), server_(server) {}
  void start();
  void send_text(std::string text) { queue({true, std::make_shared<std::string>(std::move(text))}); }
  void send_binary(std::shared_ptr<const std::string> frame) { queue({false, std::move(frame)}); }
  void status(Level level, const std::string& message) {
    send_text(Json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  }
  /// The subscription ids of this client on `channel`.
  const std::vector<uint32_t>* subscriptions_of(uint32_t channel) const {
    auto it = by_channel_.find(channel);
    return it == by_channel_.end() || it->second.empty() ? nullptr : &it->second;
  }
  void report_drops();
  bool open() const { return open_; }

 private:
  struct Frame {
    bool text;
    std::shared_ptr<const std::string> data;
  };
  void queue(Frame frame);
  void write_next();
  void read_next();
  void handle_text(const std::string& text);
  void subscribe(const Json& request);
  void unsubscribe(const Json& request);
  void client_advertise(const Json& request);
  void client_unadvertise(const Json& request);
  void client_message(const std::string& data);

  websocket::stream<beast::tcp_stream> ws_;
  Server& server_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
  std::deque<Frame> out_;
  bool writing_ = false, open_ = false;
  uint64_t dropped_ = 0, dropped_reported_ = 0;
  std::map<uint32_t, uint32_t> subscriptions_;                // subscription id -> channel id
  std::map<uint32_t, std::vector<uint32_t>> by_channel_;      // channel id -> subscription ids
  std::map<uint32_t, ClientChannel> published_;               // this client's advertised channels
  bool warned_no_plant_ = false;
};

class Server {
 public:
  Server(Session& session, net::io_context& io, const tcp::endpoint& at, const FoxgloveOptions& options,
         scene::Geometry geometry)
      : session_(session), io_(io), acceptor_(io, at), idl_(record::omgidl_schema_text()), timer_(io), scene_timer_(io),
        options_(options), tracker_(std::move(geometry)), push_writer_(session.participant()) {
    channels_[kTransformsChannel] = Channel{kTransformsChannel, "/tf", "foxglove.FrameTransforms", nullptr, true};
    channels_[kSceneChannel] = Channel{kSceneChannel, "/scene", "foxglove.SceneUpdate", nullptr, true};
    watch_for_scene();
  }

  uint16_t port() const { return acceptor_.local_endpoint().port(); }
  void start() {
    accept();
    tick();
    scene_tick();
  }
  const FoxgloveOptions& options() const { return options_; }
  /// A client's live push; false when no reader (no plant of a realtime run) takes it.
  bool push(const std::array<double, 3>& force_n, double hold_s, const std::string& source) {
    push_writer_.write(force_n, hold_s, source);
    return push_writer_.taken();
  }
  const std::map<uint32_t, Channel>& channels() const { return channels_; }
  Json server_info() const {
    return {{"op", "serverInfo"},
            {"name", "tandem"},
            {"capabilities", Json::array({"time", "clientPublish"})},
            {"supportedEncodings", Json::array({"json"})},
            {"metadata", {{"domain", std::to_string(session_.domain())},
                          {"vendor", std::string(bus::to_string(session_.participant().vendor()))}}},
            {"sessionId", std::to_string(::getpid()) + "-" + std::to_string(now_ns())}};
  }
  Json advertise(const std::vector<uint32_t>& ids) const {
    Json list = Json::array();
    for (uint32_t id : ids) {
      const Channel& c = channels_.at(id);
      if (c.derived) {
        list.push_back({{"id", c.id}, {"topic", c.topic}, {"encoding", "json"}, {"schemaName", c.type},
                        {"schema", id == kSceneChannel ? scene::scene_update_schema() : scene::frame_transforms_schema()},
                        {"schemaEncoding", "jsonschema"}});
        continue;
      }
      list.push_back({{"id", c.id}, {"topic", c.topic}, {"encoding", "cdr"}, {"schemaName", c.type},
                      {"schema", idl_}, {"schemaEncoding", "omgidl"}});
    }
    return {{"op", "advertise"}, {"channels", list}};
  }
  std::vector<uint32_t> channel_ids() const {
    std::vector<uint32_t> ids;
    for (const auto& [id, c] : channels_) ids.push_back(id);
    return ids;
  }
  void forget(Client* client) { clients_.erase(client); }
  void joined(const std::shared_ptr<Client>& client) { clients_[client.get()] = client; }

 private:
  void accept() {
    acceptor_.async_accept(net::make_strand(io_), [this](beast::error_code ec, tcp::socket socket) {
      if (!ec) std::make_shared<Client>(std::move(socket), *this)->start();
      if (acceptor_.is_open()) accept();
    });
  }
  // Every 100 ms: stop when asked, a Time frame to every client, drops reported; every second,
  // the topics discovery found since.
  void tick() {
    timer_.expires_after(std::chrono::milliseconds(100));
    timer_.async_wait([this](beast::error_code ec) {
      if (ec) return;
      if (session_.stopped()) {
        acceptor_.close();
        io_.stop();
        return;
      }
      if (ticks_++ % 10 == 0) discover();
      std::string frame(9, '\0');
      frame[0] = 0x02;
      const uint64_t t = static_cast<uint64_t>(now_ns());
      std::memcpy(frame.data() + 1, &t, 8);
      auto shared = std::make_shared<const std::string>(std::move(frame));
      for (auto& [raw, client] : clients_) {
        if (auto c = client.lock()) {
          c->send_binary(shared);
          c->report_drops();
        }
      }
      tick();
    });
  }
  // The samples the derived channels are built from, decoded, handed to the io thread.
  void watch_for_scene() {
    auto& participant = session_.participant();
    state_reader_ = participant.reader<msg::PlantState>(runtime::topics::state, reader_qos(4));
    state_reader_.on_sample([this](const msg::PlantState& s, const bus::SampleInfo&) {
      net::post(io_, [this, s] { tracker_.add(s); });
    });
    reference_reader_ = participant.reader<msg::Reference>(runtime::topics::reference, reader_qos(4));
    reference_reader_.on_sample([this](const msg::Reference& r, const bus::SampleInfo&) {
      net::post(io_, [this, r] { tracker_.add(r); });
    });
    wrench_reader_ = participant.reader<msg::HumanWrench>(runtime::topics::human_wrench, reader_qos(4));
    wrench_reader_.on_sample([this](const msg::HumanWrench& w, const bus::SampleInfo&) {
      net::post(io_, [this, w] { tracker_.add(w); });
    });
  }
  // Every 50 ms, to the clients subscribed to them: /tf once there is a state, /scene always.
  void scene_tick() {
    scene_timer_.expires_after(std::chrono::milliseconds(50));
    scene_timer_.async_wait([this](beast::error_code ec) {
      if (ec) return;
      const int64_t t = now_ns();
      if (tracker_.has_state() && subscribed(kTransformsChannel)) {
        const std::string text = tracker_.transforms(t).dump();
        deliver(kTransformsChannel, t, reinterpret_cast<const uint8_t*>(text.data()), text.size());
      }
      if (subscribed(kSceneChannel)) {
        const std::string text = tracker_.update(t).dump();
        deliver(kSceneChannel, t, reinterpret_cast<const uint8_t*>(text.data()), text.size());
      }
      scene_tick();
    });
  }
  bool subscribed(uint32_t channel) const {
    for (const auto& [raw, client] : clients_) {
      if (auto c = client.lock(); c && c->open() && c->subscriptions_of(channel)) return true;
    }
    return false;
  }

  void discover() {
    std::vector<uint32_t> added;
    for (const bus::DiscoveredEndpoint& e : session_.participant().discovery().endpoints) {
      if (e.kind != bus::EndpointKind::writer || e.topic.rfind("tandem/", 0) != 0 || known_.count(e.topic)) continue;
      known_.insert(e.topic);
      const uint32_t id = next_id_;
      const bool typed = with_message_type(e.type_name, [&](auto sample) {
        using T = decltype(sample);
        auto reader = std::make_shared<bus::Reader<T>>(session_.participant().reader<T>(e.topic, reader_qos(256)));
        bus::RawReader* raw = reader->raw();
        raw->set_on_data([this, raw, id] {
          std::vector<uint8_t> bytes;
          bus::SampleInfo info;
          while (raw->take_serialized(bytes, &info)) {
            const int64_t t = info.reception_ns ? info.reception_ns : now_ns();
            net::post(io_, [this, id, t, data = std::move(bytes)] { deliver(id, t, data.data(), data.size()); });
            bytes = {};
          }
        });
        channels_[id] = Channel{id, e.topic, e.type_name, reader};
      });
      if (typed) {
        added.push_back(id);
        ++next_id_;
      }
    }
    if (added.empty()) return;
    const std::string text = advertise(added).dump();
    for (auto& [raw, client] : clients_) {
      if (auto c = client.lock()) c->send_text(text);
    }
  }
  // Message Data: opcode 0x01, subscription id, receive time (ns), the CDR payload.
  void deliver(uint32_t channel, int64_t t, const uint8_t* data, std::size_t size) {
    for (auto& [raw, client] : clients_) {
      auto c = client.lock();
      if (!c || !c->open()) continue;
      const std::vector<uint32_t>* subs = c->subscriptions_of(channel);
      if (!subs) continue;
      for (uint32_t sub : *subs) {
        std::string frame(13 + size, '\0');
        frame[0] = 0x01;
        std::memcpy(frame.data() + 1, &sub, 4);
        const uint64_t stamp = static_cast<uint64_t>(t);
        std::memcpy(frame.data() + 5, &stamp, 8);
        if (size) std::memcpy(frame.data() + 13, data, size);
        c->send_binary(std::make_shared<const std::string>(std::move(frame)));
      }
    }
  }

  Session& session_;
  net::io_context& io_;
  tcp::acceptor acceptor_;
  const std::string& idl_;
  net::steady_timer timer_;
  uint64_t ticks_ = 0;
  uint32_t next_id_ = kSceneChannel + 1;
  std::set<std::string> known_;
  net::steady_timer scene_timer_;
  FoxgloveOptions options_;
  scene::Tracker tracker_;                      // the io thread's
  bus::Reader<msg::PlantState> state_reader_;
  bus::Reader<msg::Reference> reference_reader_;
  bus::Reader<msg::HumanWrench> wrench_reader_;
  PushWriter push_writer_;   // from the start: a plant matches it before the first push
  std::map<uint32_t, Channel> channels_;
  std::map<Client*, std::weak_ptr<Client>> clients_;
};

void Client::start() {
  // Read the upgrade request first, to answer with the subprotocol only when it was offered.
  http::async_read(ws_.next_layer(), buffer_, request_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec || !websocket::is_upgrade(self->request_)) return;
    const std::string offered(self->request_[http::field::sec_websocket_protocol]);
    const bool foxglove = offered.find(kSubprotocol) != std::string::npos;
    self->ws_.set_option(websocket::stream_base::decorator([foxglove](websocket::response_type& res) {
      if (foxglove) res.set(http::field::sec_websocket_protocol, kSubprotocol);
      res.set(http::field::server, "tandem-monitor foxglove");
    }));
    self->ws_.async_accept(self->request_, [self, foxglove](beast::error_code ec2) {
      if (ec2) return;
      self->open_ = true;
      self->server_.joined(self);
      self->send_text(self->server_.server_info().dump());
      if (!foxglove) self->status(kWarning, std::string("the client did not offer the subprotocol ") + kSubprotocol);
      const auto ids = self->server_.channel_ids();
      if (!ids.empty()) self->send_text(self->server_.advertise(ids).dump());
      self->buffer_.clear();
      self->read_next();
    });
  });
}

void Client::read_next() {
  ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) {
      self->open_ = false;
      self->server_.forget(self.get());
      return;
    }
    const bool text = self->ws_.got_text();
    const std::string data = beast::buffers_to_string(self->buffer_.data());
    self->buffer_.consume(self->buffer_.size());
    if (text) {
      self->handle_text(data);
    } else {
      self->client_message(data);
    }
    self->read_next();
  });
}

void Client::handle_text(const std::string& text) {
  const Json request = Json::parse(text, nullptr, false);
  if (request.is_discarded() || !request.is_object()) {
    return status(kError, "not a JSON object: '" + text.substr(0, 80) + "': expected {\"op\": ...}");
  }
  const std::string op = request.contains("op") && request["op"].is_string() ? request["op"].get<std::string>() : "";
  if (op == "subscribe") return subscribe(request);
  if (op == "unsubscribe") return unsubscribe(request);
  if (op == "advertise") return client_advertise(request);
  if (op == "unadvertise") return client_unadvertise(request);
  status(kError, "op '" + op + "' is not supported: expected subscribe, unsubscribe, advertise or unadvertise");
}

void Client::subscribe(const Json& request) {
  if (!request.contains("subscriptions") || !request["subscriptions"].is_array()) {
    return status(kError, "subscribe: expected \"subscriptions\": [{\"id\": N, \"channelId\": N}, ...]");
  }
  for (const Json& s : request["subscriptions"]) {
    if (!s.is_object() || !s.contains("id") || !s["id"].is_number_unsigned() || !s.contains("channelId") ||
        !s["channelId"].is_number_unsigned()) {
      status(kError, "subscribe: " + s.dump() + ": expected {\"id\": N, \"channelId\": N} with unsigned integers");
      continue;
    }
    const auto id = s["id"].get<uint32_t>();
    const auto channel = s["channelId"].get<uint32_t>();
    if (!server_.channels().count(channel)) {
      status(kError, "subscribe: channel " + std::to_string(channel) + " is not advertised");
      continue;
    }
    if (subscriptions_.count(id)) {
      status(kError, "subscribe: subscription id " + std::to_string(id) + " is already in use");
      continue;
    }
    subscriptions_[id] = channel;
    by_channel_[channel].push_back(id);
  }
}

namespace {

bool is_twist(const std::string& schema) { return schema == "geometry_msgs/msg/Twist" || schema == "geometry_msgs/Twist"; }
constexpr const char* kPushSchema = "tandem::HumanForceCmd";

// A finite number at `key` of `object`, else nullopt.
std::optional<double> finite_number(const Json& object, const char* key) {
  if (!object.is_object() || !object.contains(key) || !object[key].is_number()) return std::nullopt;
  const double v = object[key].get<double>();
  return std::isfinite(v) ? std::optional<double>(v) : std::nullopt;
}

}  // namespace

// clientPublish: the channels a client will publish on. Only JSON Twists (Teleop) and JSON
// HumanForceCmds are taken; anything else is refused with the reason.
void Client::client_advertise(const Json& request) {
  if (!request.contains("channels") || !request["channels"].is_array()) {
    return status(kError, "advertise: expected \"channels\": [{\"id\": N, \"topic\": ..., \"encoding\": \"json\", "
                          "\"schemaName\": ...}, ...]");
  }
  for (const Json& c : request["channels"]) {
    if (!c.is_object() || !c.contains("id") || !c["id"].is_number_unsigned() || !c.contains("topic") ||
        !c["topic"].is_string() || !c.contains("encoding") || !c["encoding"].is_string()) {
      status(kError, "advertise: " + c.dump() + ": expected {\"id\": N, \"topic\": \"...\", \"encoding\": \"json\", "
                     "\"schemaName\": \"...\"}");
      continue;
    }
    const auto id = c["id"].get<uint32_t>();
    const std::string topic = c["topic"].get<std::string>();
    const std::string encoding = c["encoding"].get<std::string>();
    const std::string schema = c.contains("schemaName") && c["schemaName"].is_string() ? c["schemaName"].get<std::string>() : "";
    if (encoding != "json") {
      status(kError, "advertise: channel " + std::to_string(id) + " (" + topic + "): encoding '" + encoding +
                     "' is not supported: expected json");
      continue;
    }
    if (!is_twist(schema) && schema != kPushSchema) {
      status(kError, "advertise: channel " + std::to_string(id) + " (" + topic + "): schema '" + schema +
                     "' is not one this server takes: expected geometry_msgs/msg/Twist (a push of --teleop-force-n "
                     "per unit of linear) or " + kPushSchema + " ({\"force_n\": [x, y, z], \"hold_s\": s})");
      continue;
    }
    published_[id] = ClientChannel{topic, encoding, schema};
  }
}

void Client::client_unadvertise(const Json& request) {
  if (!request.contains("channelIds") || !request["channelIds"].is_array()) {
    return status(kError, "unadvertise: expected \"channelIds\": [N, ...]");
  }
  for (const Json& id : request["channelIds"]) {
    if (!id.is_number_unsigned() || !published_.erase(id.get<uint32_t>())) {
      status(kError, "unadvertise: " + id.dump() + " is not a channel this client advertised");
    }
  }
}

// Client Message Data: opcode 0x01, the client's channel id, the JSON message.
void Client::client_message(const std::string& data) {
  if (data.size() < 5 || static_cast<uint8_t>(data[0]) != 0x01) {
    return status(kError, "binary message of " + std::to_string(data.size()) + " bytes" +
                              (data.empty() ? "" : " with opcode " + std::to_string(static_cast<uint8_t>(data[0]))) +
                              ": expected Client Message Data (opcode 1, a channel id, the message)");
  }
  uint32_t id = 0;
  std::memcpy(&id, data.data() + 1, 4);
  const auto it = published_.find(id);
  if (it == published_.end()) {
    return status(kError, "client message on channel " + std::to_string(id) + ", which this client did not advertise");
  }
  const ClientChannel& channel = it->second;
  const Json message = Json::parse(data.begin() + 5, data.end(), nullptr, false);
  const auto refuse = [&](const std::string& why) {
    status(kError, "client message on channel " + std::to_string(id) + " (" + channel.topic + "): " + why);
  };
  if (message.is_discarded() || !message.is_object()) return refuse("not a JSON object: '" + data.substr(5, 80) + "'");
  const FoxgloveOptions& options = server_.options();
  std::array<double, 3> force{};
  double hold_s = options.teleop_hold_s;
  if (is_twist(channel.schema_name)) {
    // Teleop: linear x, y, z (the panel's button values) times the force per unit.
    const Json linear = message.contains("linear") ? message["linear"] : Json();
    const char* axes[] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      const auto v = linear.is_object() && linear.contains(axes[a]) ? finite_number(linear, axes[a]) : std::optional<double>(0.0);
      if (!v) return refuse(std::string("linear.") + axes[a] + " = " + (linear.is_object() ? linear.value(axes[a], Json()).dump() : "missing") +
                            ": expected a finite number");
      force[static_cast<std::size_t>(a)] = *v * options.teleop_force_n;
    }
  } else {
    if (!message.contains("force_n") || !message["force_n"].is_array() || message["force_n"].size() != 3) {
      return refuse("force_n = " + message.value("force_n", Json()).dump() + ": expected [x, y, z] in N");
    }
    for (std::size_t a = 0; a < 3; ++a) {
      const Json& v = message["force_n"][a];
      if (!v.is_number() || !std::isfinite(v.get<double>())) {
        return refuse("force_n[" + std::to_string(a) + "] = " + v.dump() + ": expected a finite number (N)");
      }
      force[a] = v.get<double>();
    }
    if (message.contains("hold_s")) {
      const auto h = finite_number(message, "hold_s");
      if (!h || *h < 0.0) return refuse("hold_s = " + message["hold_s"].dump() + ": expected a number >= 0 (s)");
      hold_s = *h;
    }
  }
  if (!server_.push(force, hold_s, "foxglove:" + channel.topic) && !warned_no_plant_) {
    warned_no_plant_ = true;
    status(kWarning, "client message on channel " + std::to_string(id) + " (" + channel.topic + "): no plant takes "
                     "live pushes (tandem/human_force_cmd has no reader: is a realtime run up?)");
  }
}

void Client::unsubscribe(const Json& request) {
  if (!request.contains("subscriptionIds") || !request["subscriptionIds"].is_array()) {
    return status(kError, "unsubscribe: expected \"subscriptionIds\": [N, ...]");
  }
  for (const Json& s : request["subscriptionIds"]) {
    if (!s.is_number_unsigned() || !subscriptions_.count(s.get<uint32_t>())) {
      status(kError, "unsubscribe: " + s.dump() + " is not a subscription of this client");
      continue;
    }
    const auto id = s.get<uint32_t>();
    auto& list = by_channel_[subscriptions_[id]];
    list.erase(std::remove(list.begin(), list.end(), id), list.end());
    subscriptions_.erase(id);
  }
}

void Client::queue(Frame frame) {
  if (!open_) return;
  if (out_.size() >= kMaxQueuedFrames) {
    // The oldest message frame goes (never the one being written, never a text frame).
    for (auto it = out_.begin() + (writing_ ? 1 : 0); it != out_.end(); ++it) {
      if (!it->text) {
        out_.erase(it);
        ++dropped_;
        break;
      }
    }
  }
  out_.push_back(std::move(frame));
  if (!writing_) write_next();
}

void Client::report_drops() {
  if (dropped_ == dropped_reported_) return;
  status(kWarning, "this client does not keep up: " + std::to_string(dropped_ - dropped_reported_) +
                       " message frames dropped (" + std::to_string(dropped_) + " in all)");
  dropped_reported_ = dropped_;
}

void Client::write_next() {
  if (out_.empty() || !open_) {
    writing_ = false;
    return;
  }
  writing_ = true;
  ws_.text(out_.front().text);
  ws_.async_write(net::buffer(*out_.front().data), [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (!self->out_.empty()) self->out_.pop_front();
    if (ec) {
      self->open_ = false;
      self->writing_ = false;
      self->out_.clear();
      return;
    }
    self->write_next();
  });
}

bool loopback(const net::ip::address& a) { return a.is_loopback(); }

}  // namespace

int run_foxglove(Session& session, const Options&, const FoxgloveOptions& fox) {
  session.wait_while_a_system_starts(std::chrono::seconds(30));
  // The vehicle the scene draws: the plant's geometry of the run's parameters.
  scene::Geometry geometry;
  try {
    const auto params = config::load_params(fox.params_file.empty() ? std::nullopt : std::optional<std::filesystem::path>(fox.params_file),
                                            fox.sets);
    geometry = scene::geometry_of(params.plant.vehicle);
  } catch (const std::exception& e) {
    throw MonitorError(std::string("the scene's parameters: ") + e.what());
  }
  beast::error_code ec;
  const auto address = net::ip::make_address(fox.listen, ec);
  if (ec) throw MonitorError("--listen '" + fox.listen + "': not an IP address: expected e.g. 127.0.0.1");
  if (!loopback(address)) {
    std::fprintf(stderr, "tandem-monitor: warning: --listen %s is not a loopback address: any host that reaches it "
                         "sees every topic of the system\n", fox.listen.c_str());
  }
  net::io_context io(1);
  std::unique_ptr<Server> server;
  try {
    server = std::make_unique<Server>(session, io, tcp::endpoint(address, static_cast<uint16_t>(fox.port)), fox,
                                      std::move(geometry));
  } catch (const boost::system::system_error& e) {
    throw MonitorError("cannot listen on " + fox.listen + ":" + std::to_string(fox.port) + ": " + e.code().message());
  }
  server->start();
  std::printf("tandem-monitor foxglove: listening on ws://%s:%u (subprotocol %s)\n", fox.listen.c_str(),
              static_cast<unsigned>(server->port()), kSubprotocol);
  std::fflush(stdout);
  io.run();
  return 0;
}

}  // namespace tandem::monitor
