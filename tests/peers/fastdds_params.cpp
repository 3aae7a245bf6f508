// A ROS 2 parameter client (rcl_interfaces get_parameters / set_parameters) on Fast DDS
// speaking rmw_fastrtps's request/reply mapping (the "Enhanced" mapping, as
// fastdds_trigger.cpp): the payload is the bare request; related_sample_identity
// carries the client's reply-reader GUID; the reply's related_sample_identity names the
// request's sample, which the client matches.
//
// build: g++ -std=c++17 -O1 fastdds_params.cpp -lfastrtps -lfastcdr -o fastdds_params
// usage: fastdds_params NODE TIMEOUT_S   (NODE: /trifuse)
// Calls, in order, and prints one JSON line each:
//   get frame_id, gyro_range_dps       -> {"call":"get","values":[[type, value], ...]}
//   set frame_id = "fast_imu"          -> {"call":"set","results":[[ok, "reason"]]}
//   set gyro_range_dps = 150 (int)     -> {"call":"set", ...}   (read-only: refused)
//   get frame_id                       -> {"call":"get", ...}
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastrtps/rtps/common/WriteParams.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <thread>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::rtps::WriteParams;

constexpr uint32_t MAX_BYTES = 65536;

// A whole serialized payload (encapsulation included), passed through as it is.
struct Raw {
    std::vector<char> bytes;
};

class RawType : public TopicDataType {
public:
    explicit RawType(const std::string& name) {
        setName(name.c_str());
        m_typeSize = MAX_BYTES;
        m_isGetKeyDefined = false;
    }
    bool serialize(void* d, SerializedPayload_t* p) override {
        auto& r = *static_cast<Raw*>(d);
        if (r.bytes.size() > p->max_size) return false;
        std::memcpy(p->data, r.bytes.data(), r.bytes.size());
        p->length = static_cast<uint32_t>(r.bytes.size());
        return true;
    }
    bool deserialize(SerializedPayload_t* p, void* d) override {
        auto& r = *static_cast<Raw*>(d);
        r.bytes.assign(reinterpret_cast<char*>(p->data), reinterpret_cast<char*>(p->data) + p->length);
        return true;
    }
    std::function<uint32_t()> getSerializedSizeProvider(void* d) override {
        auto n = static_cast<uint32_t>(static_cast<Raw*>(d)->bytes.size());
        return [n] { return n; };
    }
    void* createData() override { return new Raw(); }
    void deleteData(void* d) override { delete static_cast<Raw*>(d); }
    bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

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

struct Service {
    DataWriter* w;
    DataReader* r;
};

// Sends `req` (resent every second until discovery has matched) and returns the reply
// payload, or an empty one after `timeout` s.
std::vector<char> call(Service& sv, const Raw& req, double timeout) {
    auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    double next_send = 0;
    std::vector<eprosima::fastrtps::rtps::SequenceNumber_t> sent;
    while (elapsed() < timeout) {
        if (elapsed() >= next_send) {
            WriteParams wp;
            wp.related_sample_identity().writer_guid() = sv.r->guid();
            Raw copy = req;
            if (sv.w->write(&copy, wp)) sent.push_back(wp.sample_identity().sequence_number());
            next_send = elapsed() + 1.0;
        }
        Raw rep;
        SampleInfo info;
        while (sv.r->take_next_sample(&rep, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) continue;
            auto& rel = info.related_sample_identity;
            bool ours = rel.writer_guid() == sv.w->guid() || rel.writer_guid() == sv.r->guid();
            bool our_seq = false;
            for (auto& s : sent) our_seq |= rel.sequence_number() == s;
            if (ours && our_seq) return rep.bytes;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return {};
}

// Serialises a request body with `fill`, encapsulation first.
Raw request(const std::function<void(Cdr&)>& fill) {
    std::vector<char> buf(MAX_BYTES);
    FastBuffer fb(buf.data(), buf.size());
    Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    c.serialize_encapsulation();
    fill(c);
    buf.resize(c.getSerializedDataLength());
    return Raw{buf};
}

std::string get(Service& sv, const std::vector<std::string>& names, double timeout) {
    auto rep = call(sv, request([&](Cdr& c) { c << names; }), timeout);
    if (rep.empty()) return "";
    FastBuffer fb(rep.data(), rep.size());
    Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    c.read_encapsulation();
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
    FastBuffer fb(rep.data(), rep.size());
    Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    c.read_encapsulation();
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
    auto* dp = DomainParticipantFactory::get_instance()->create_participant(0, PARTICIPANT_QOS_DEFAULT);
    if (!dp) return 3;
    Publisher* pub = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    DataWriterQos wq = DATAWRITER_QOS_DEFAULT;  // reliable, volatile
    wq.history().kind = KEEP_LAST_HISTORY_QOS;
    wq.history().depth = 10;
    DataReaderQos rq = DATAREADER_QOS_DEFAULT;
    rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
    rq.history().kind = KEEP_LAST_HISTORY_QOS;
    rq.history().depth = 10;
    auto service = [&](const std::string& srv, const std::string& type) {
        std::string t = "rcl_interfaces::srv::dds_::" + type;
        TypeSupport(new RawType(t + "_Request_")).register_type(dp);
        TypeSupport(new RawType(t + "_Response_")).register_type(dp);
        Topic* tq = dp->create_topic("rq" + node + "/" + srv + "Request", t + "_Request_", TOPIC_QOS_DEFAULT);
        Topic* tr = dp->create_topic("rr" + node + "/" + srv + "Reply", t + "_Response_", TOPIC_QOS_DEFAULT);
        return Service{pub->create_datawriter(tq, wq), sub->create_datareader(tr, rq)};
    };
    Service g = service("get_parameters", "GetParameters");
    Service s = service("set_parameters", "SetParameters");
    Value frame;
    frame.type = 4;
    frame.s = "fast_imu";
    Value range;
    range.type = 2;
    range.i = 150;
    std::vector<std::string> lines = {
        get(g, {"frame_id", "gyro_range_dps"}, timeout),
        set(s, "frame_id", frame, timeout),
        set(s, "gyro_range_dps", range, timeout),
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
