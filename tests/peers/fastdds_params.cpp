// A ROS 2 parameter client (rcl_interfaces get_parameters / set_parameters) on Fast DDS
// speaking rmw_fastrtps's request/reply mapping (fastdds_rpc.hpp).
//
// build: g++ -std=c++17 -O1 fastdds_params.cpp -lfastrtps -lfastcdr -o fastdds_params
// usage: fastdds_params NODE TIMEOUT_S   (NODE: /trifuse)
// Calls, in order, and prints one JSON line each:
//   get frame_id, gyro_range_dps       -> {"call":"get","values":[[type, value], ...]}
//   set frame_id = "fast_imu"          -> {"call":"set","results":[[ok, "reason"]]}
//   set baud = 115200 (int)            -> {"call":"set", ...}   (read-only: refused)
//   get frame_id                       -> {"call":"get", ...}
#include "fastdds_rpc.hpp"

#include <cstdio>

// rcl_interfaces/ParameterValue, only the fields this client uses filled.
struct Value {
    uint8_t type = 0;
    bool b = false;
    int64_t i = 0;
    double d = 0;
    std::string s;
};

void write_value(Cdr& c, const Value& v) {
    c << v.type << v.b << v.i << v.d << v.s;
    c << std::vector<uint8_t>() << std::vector<bool>() << std::vector<int64_t>() << std::vector<double>()
      << std::vector<std::string>();
}

Value read_value(Cdr& c) {
    Value v;
    c >> v.type >> v.b >> v.i >> v.d >> v.s;
    std::vector<uint8_t> bytes;
    std::vector<bool> bools;
    std::vector<int64_t> ints;
    std::vector<double> doubles;
    std::vector<std::string> strings;
    c >> bytes >> bools >> ints >> doubles >> strings;
    return v;
}

std::string json_value(const Value& v) {
    char buf[64];
    switch (v.type) {
        case 1: return std::string("[1, ") + (v.b ? "true" : "false") + "]";
        case 2: std::snprintf(buf, sizeof buf, "[2, %lld]", static_cast<long long>(v.i)); return buf;
        case 3: std::snprintf(buf, sizeof buf, "[3, %.17g]", v.d); return buf;
        case 4: return "[4, \"" + v.s + "\"]";
        default: std::snprintf(buf, sizeof buf, "[%u, null]", v.type); return buf;
    }
}

std::string get(Service& sv, const std::vector<std::string>& names, double timeout) {
    auto rep = call(sv, request([&](Cdr& c) { c << names; }), timeout);
    if (rep.empty()) return "";
    ReplyReader rr(std::move(rep));
    Cdr& c = rr.c;
    uint32_t n = 0;
    c >> n;
    std::string out = "{\"call\": \"get\", \"values\": [";
    for (uint32_t k = 0; k < n; ++k) out += (k ? ", " : "") + json_value(read_value(c));
    return out + "]}";
}

std::string set(Service& sv, const std::string& name, const Value& v, double timeout) {
    auto rep = call(sv,
                    request([&](Cdr& c) {
                        c << static_cast<uint32_t>(1) << name;
                        write_value(c, v);
                    }),
                    timeout);
    if (rep.empty()) return "";
    ReplyReader rr(std::move(rep));
    Cdr& c = rr.c;
    uint32_t n = 0;
    c >> n;
    std::string out = "{\"call\": \"set\", \"results\": [";
    for (uint32_t k = 0; k < n; ++k) {
        bool ok = false;
        std::string reason;
        c >> ok >> reason;
        out += std::string(k ? ", " : "") + "[" + (ok ? "true" : "false") + ", \"" + reason + "\"]";
    }
    return out + "]}";
}

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: fastdds_params NODE TIMEOUT_S\n");
        return 2;
    }
    std::string node = argv[1];
    double timeout = std::atof(argv[2]);
    auto* dp = DomainParticipantFactory::get_instance()->create_participant(0, peer_participant_qos());
    if (!dp) return 3;
    Publisher* pub = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    auto service = [&](const std::string& srv, const std::string& type) {
        return make_service(dp, pub, sub, node + "/" + srv, "rcl_interfaces::srv::dds_::" + type);
    };
    Service g = service("get_parameters", "GetParameters");
    Service s = service("set_parameters", "SetParameters");
    Value frame;
    frame.type = 4;
    frame.s = "fast_imu";
    Value baud;
    baud.type = 2;
    baud.i = 115200;
    std::vector<std::string> lines = {
        get(g, {"frame_id", "gyro_range_dps"}, timeout),
        set(s, "frame_id", frame, timeout),
        set(s, "baud", baud, timeout),
        get(g, {"frame_id"}, timeout),
    };
    int rc = 0;
    for (auto& l : lines) {
        if (l.empty()) {
            std::printf("{\"error\": \"no reply\"}\n");
            rc = 1;
        } else {
            std::printf("%s\n", l.c_str());
        }
    }
    std::fflush(stdout);
    dp->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(dp);
    return rc;
}
