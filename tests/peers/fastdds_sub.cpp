// Fast DDS (eProsima, the DDS under rmw_fastrtps) subscriber: a real ROS 2-compatible
// peer in C++. Receives imu/data_raw, imu/data, imu/mag and imu/temperature with
// sensor-data QoS and writes one JSON line per message, in the format of
// cyclone_sub.py, so check_bag.py compares them with the bag field for field.
// The types are decoded by hand with Fast CDR (no fastddsgen): field order and types
// follow msg_mapping/msg/.
//
// build: g++ -std=c++17 -O1 fastdds_sub.cpp -lfastrtps -lfastcdr -o fastdds_sub
// usage: fastdds_sub OUT.jsonl SECONDS     (prints "ready", then "received N")
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "fastdds_security.hpp"

#include <array>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

using namespace eprosima::fastdds::dds;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

// One decoded message: its header and the JSON fields after it.
struct Msg {
    int32_t sec = 0;
    uint32_t nanosec = 0;
    std::string frame_id;
    std::string fields;
};

static std::string num(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}

static std::string list(Cdr& c, int n) {
    std::string s = "[";
    for (int i = 0; i < n; ++i) {
        double v;
        c >> v;
        s += (i ? ", " : "") + num(v);
    }
    return s + "]";
}

enum class Kind { Imu, Mag, Temperature };

// A read-only type: decodes the payload into a Msg.
class HandType : public TopicDataType {
public:
    HandType(const char* name, Kind kind) : kind_(kind) {
        setName(name);
        m_typeSize = 4096;
        m_isGetKeyDefined = false;
    }
    bool serialize(void*, SerializedPayload_t*) override { return false; }
    bool deserialize(SerializedPayload_t* p, void* data) override {
        Msg& m = *static_cast<Msg*>(data);
        FastBuffer fb(reinterpret_cast<char*>(p->data), p->length);
        Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
        try {
            c.read_encapsulation();
            c >> m.sec >> m.nanosec >> m.frame_id;
            if (kind_ == Kind::Imu) {
                std::string o = list(c, 4), oc = list(c, 9), w = list(c, 3), wc = list(c, 9),
                            a = list(c, 3), ac = list(c, 9);
                m.fields = "\"orientation\": " + o + ", \"orientation_covariance\": " + oc +
                           ", \"angular_velocity\": " + w + ", \"angular_velocity_covariance\": " + wc +
                           ", \"linear_acceleration\": " + a +
                           ", \"linear_acceleration_covariance\": " + ac;
            } else if (kind_ == Kind::Mag) {
                std::string b = list(c, 3), bc = list(c, 9);
                m.fields = "\"magnetic_field\": " + b + ", \"magnetic_field_covariance\": " + bc;
            } else {
                double t, v;
                c >> t >> v;
                m.fields = "\"temperature\": " + num(t) + ", \"variance\": " + num(v);
            }
        } catch (...) {
            return false;
        }
        return true;
    }
    std::function<uint32_t()> getSerializedSizeProvider(void*) override {
        return [] { return 4096u; };
    }
    void* createData() override { return new Msg(); }
    void deleteData(void* d) override { delete static_cast<Msg*>(d); }
    bool getKey(void*, InstanceHandle_t*, bool) override { return false; }

private:
    Kind kind_;
};

// Receive time, ns since the epoch (CLOCK_REALTIME, as the node's stamps).
static long long recv_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::system_clock::now().time_since_epoch()).count();
}

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: fastdds_sub OUT.jsonl SECONDS [wide|reliable10|sensor]\n");
        return 2;
    }
    FILE* out = std::fopen(argv[1], "w");
    if (!out) return 2;
    double seconds = std::atof(argv[2]);
    auto* dp = DomainParticipantFactory::get_instance()->create_participant(0, peer_participant_qos());
    if (!dp) return 3;
    struct T { const char* topic; const char* type; Kind kind; const char* name; };
    std::vector<T> ts = {
        {"rt/imu/data_raw", "sensor_msgs::msg::dds_::Imu_", Kind::Imu, "imu/data_raw"},
        {"rt/imu/data", "sensor_msgs::msg::dds_::Imu_", Kind::Imu, "imu/data"},
        {"rt/imu/mag", "sensor_msgs::msg::dds_::MagneticField_", Kind::Mag, "imu/mag"},
        {"rt/imu/temperature", "sensor_msgs::msg::dds_::Temperature_", Kind::Temperature, "imu/temperature"},
    };
    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    DataReaderQos rq = DATAREADER_QOS_DEFAULT;
    // wide: best effort, keep last 1000; reliable10: rclcpp's default subscription
    // (reliable, volatile, keep last 10); sensor: SensorDataQoS (best effort, keep last 5).
    std::string mode = argc > 3 ? argv[3] : "wide";
    rq.reliability().kind = mode == "reliable10" ? RELIABLE_RELIABILITY_QOS : BEST_EFFORT_RELIABILITY_QOS;
    rq.durability().kind = VOLATILE_DURABILITY_QOS;
    rq.history().kind = KEEP_LAST_HISTORY_QOS;
    rq.history().depth = mode == "wide" ? 1000 : mode == "reliable10" ? 10 : 5;
    std::vector<std::pair<const char*, DataReader*>> readers;
    for (auto& t : ts) {
        TypeSupport type(new HandType(t.type, t.kind));
        type.register_type(dp);  // registering a name twice is harmless
        Topic* topic = dp->create_topic(t.topic, t.type, TOPIC_QOS_DEFAULT);
        if (!topic) return 4;
        DataReader* r = sub->create_datareader(topic, rq);
        // Under SROS2 the peer's access control refuses a reader its permissions do not
        // grant: it is then not matched on that topic and receives nothing there.
        if (!r) {
            std::fprintf(stderr, "refused: %s (no permission)\n", t.topic);
            continue;
        }
        readers.push_back({t.name, r});
    }
    std::printf("ready\n");
    std::fflush(stdout);
    auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    long n = 0;
    Msg m;
    SampleInfo info;
    while (std::chrono::steady_clock::now() < end) {
        bool got = false;
        for (auto& [name, r] : readers) {
            while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
                if (!info.valid_data) continue;
                std::fprintf(out,
                             "{\"topic\": \"%s\", \"sec\": %d, \"nanosec\": %u, \"frame_id\": \"%s\", \"recv_ns\": %lld, %s}\n",
                             name, m.sec, m.nanosec, m.frame_id.c_str(), recv_ns(), m.fields.c_str());
                ++n;
                got = true;
            }
        }
        if (!got) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::fclose(out);
    std::printf("received %ld\n", n);
    std::fflush(stdout);
    for (auto& [name, r] : readers) sub->delete_datareader(r);
    dp->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(dp);
    return 0;
}
