// `list`: participants (vendor, host, process), topics (type, writers, readers), from discovery.
#include <algorithm>
#include <cstdio>
#include <map>
#include <set>

#include "monitor.hpp"

namespace tandem::monitor {

namespace {

std::string vendor_name(uint16_t id) {
  switch (id) {
    case 0x0101: return "RTI Connext DDS";
    case 0x0102: return "OpenSplice DDS";
    case 0x0103: return "OpenDDS";
    case 0x010f: return "eProsima Fast DDS";
    case 0x0110: return "Eclipse Cyclone DDS";
    default: break;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "unknown (0x%04x)", id);
  return buf;
}

std::string hex16(uint16_t id) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%04x", id);
  return buf;
}

// Tandem's USER_DATA: "tandem;name=..;pid=..;host=..;vendor=..". Anything else: empty.
std::map<std::string, std::string> tandem_user_data(const std::string& text) {
  std::map<std::string, std::string> out;
  if (text.rfind("tandem;", 0) != 0) return out;
  std::size_t pos = 7;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find(';', pos), text.size());
    const std::string item = text.substr(pos, end - pos);
    if (const std::size_t eq = item.find('='); eq != std::string::npos) out[item.substr(0, eq)] = item.substr(eq + 1);
    pos = end + 1;
  }
  return out;
}

std::string text_or_dash(const Json& v) {
  if (v.is_null()) return "-";
  if (v.is_string()) return v.get<std::string>().empty() ? "-" : v.get<std::string>();
  return v.dump();
}

void print_table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> width(head.size());
  for (std::size_t c = 0; c < head.size(); ++c) width[c] = head[c].size();
  for (const auto& r : rows)
    for (std::size_t c = 0; c < r.size(); ++c) width[c] = std::max(width[c], r[c].size());
  auto line = [&](const std::vector<std::string>& r) {
    std::string out;
    for (std::size_t c = 0; c < r.size(); ++c) {
      out += r[c];
      if (c + 1 < r.size()) out += std::string(width[c] - r[c].size() + 2, ' ');
    }
    std::printf("%s\n", out.c_str());
  };
  line(head);
  for (const auto& r : rows) line(r);
}

}  // namespace

int run_list(Session& session, const Options& options, const ListOptions& list) {
  // Discovery is asynchronous: give SPDP/SEDP the time to go around (a few announcements).
  if (!session.sleep_for(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(list.wait_s)))) return 130;
  const bus::DiscoverySnapshot snap = session.participant().discovery();

  std::set<std::string> skipped;   // the monitor itself, unless --all
  Json participants = Json::array();
  std::map<std::string, std::string> label;   // participant guid -> what tables show
  for (const auto& p : snap.participants) {
    if (p.local && !list.all) {
      skipped.insert(p.guid);
      continue;
    }
    const auto ud = tandem_user_data(p.user_data);
    Json j;
    j["guid"] = p.guid;
    j["vendor_id"] = hex16(p.vendor_id);
    j["vendor"] = vendor_name(p.vendor_id);
    j["name"] = p.name;
    j["tandem"] = !ud.empty();
    j["service"] = ud.count("name") ? Json(ud.at("name")) : Json(nullptr);
    j["host"] = ud.count("host") ? Json(ud.at("host")) : Json(nullptr);
    j["pid"] = ud.count("pid") ? Json(std::stol(ud.at("pid"))) : Json(nullptr);
    j["tandem_vendor"] = ud.count("vendor") ? Json(ud.at("vendor")) : Json(nullptr);
    j["local"] = p.local;
    j["writers"] = 0;
    j["readers"] = 0;
    label[p.guid] = !ud.empty() && !ud.at("name").empty() ? ud.at("name") : (p.name.empty() ? p.guid.substr(0, 8) : p.name);
    participants.push_back(std::move(j));
  }

  std::sort(participants.begin(), participants.end(), [&](const Json& a, const Json& b) {
    return label[a["guid"].get<std::string>()] < label[b["guid"].get<std::string>()];
  });

  struct TopicRow {
    std::set<std::string> types;
    Json writers = Json::array(), readers = Json::array();
  };
  std::map<std::string, TopicRow> topics;
  for (const auto& e : snap.endpoints) {
    if (skipped.count(e.participant_guid)) continue;
    auto& row = topics[e.topic];
    row.types.insert(e.type_name);
    Json j;
    j["participant"] = label.count(e.participant_guid) ? label[e.participant_guid] : e.participant_guid.substr(0, 8);
    j["participant_guid"] = e.participant_guid;
    j["guid"] = e.guid;
    j["reliability"] = e.reliability == bus::Reliability::reliable ? "reliable" : "best_effort";
    j["durability"] = e.durability == bus::Durability::volatile_ ? "volatile" : "transient_local";
    (e.kind == bus::EndpointKind::writer ? row.writers : row.readers).push_back(std::move(j));
    for (auto& p : participants) {
      if (p["guid"] == e.participant_guid) p[e.kind == bus::EndpointKind::writer ? "writers" : "readers"] = p[e.kind == bus::EndpointKind::writer ? "writers" : "readers"].get<int>() + 1;
    }
  }

  Json topic_list = Json::array();
  for (auto& [name, row] : topics) {
    Json j;
    j["name"] = name;
    j["types"] = Json(std::vector<std::string>(row.types.begin(), row.types.end()));
    j["writers"] = row.writers;
    j["readers"] = row.readers;
    topic_list.push_back(std::move(j));
  }

  if (options.json) {
    Json out;
    out["domain"] = session.domain();
    out["monitor_vendor"] = std::string(bus::to_string(session.participant().vendor()));
    out["participants"] = participants;
    out["topics"] = topic_list;
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }

  std::printf("domain %d, seen from %s: %zu participants, %zu topics\n\n", session.domain(),
              session.participant().library_version().c_str(), participants.size(), topic_list.size());
  std::vector<std::vector<std::string>> rows;
  for (const auto& p : participants) {
    rows.push_back({text_or_dash(p["service"].is_null() ? p["name"] : p["service"]), p["vendor"].get<std::string>(),
                    text_or_dash(p["host"]), text_or_dash(p["pid"]), std::to_string(p["writers"].get<int>()),
                    std::to_string(p["readers"].get<int>()), p["guid"].get<std::string>().substr(0, 24)});
  }
  print_table({"PARTICIPANT", "VENDOR", "HOST", "PID", "WRITERS", "READERS", "GUID PREFIX"}, rows);
  std::printf("\n");
  rows.clear();
  for (const auto& t : topic_list) {
    std::string types, writers, readers;
    for (const auto& ty : t["types"]) types += (types.empty() ? "" : ",") + ty.get<std::string>();
    for (const auto& w : t["writers"]) writers += (writers.empty() ? "" : ",") + w["participant"].get<std::string>();
    for (const auto& r : t["readers"]) readers += (readers.empty() ? "" : ",") + r["participant"].get<std::string>();
    rows.push_back({t["name"].get<std::string>(), types, std::to_string(t["writers"].size()) + " " + (writers.empty() ? "-" : writers),
                    std::to_string(t["readers"].size()) + " " + (readers.empty() ? "-" : readers)});
  }
  print_table({"TOPIC", "TYPE", "WRITERS", "READERS"}, rows);
  return 0;
}

}  // namespace tandem::monitor
