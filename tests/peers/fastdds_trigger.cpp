// A std_srvs/Trigger client on Fast DDS speaking rmw_fastrtps's request/reply mapping
// (the "Enhanced" RPC-over-DDS mapping): the request payload is the bare Trigger
// request; its related_sample_identity carries the client's reply-reader GUID (as
// rmw_fastrtps's rmw_send_request sets it); the server answers with
// related_sample_identity = the request's sample identity, which the client matches
// (rmw_fastrtps accepts the request writer's or the reply reader's GUID there).
//
// build: g++ -std=c++17 -O1 fastdds_trigger.cpp -lfastrtps -lfastcdr -o fastdds_trigger
// usage: fastdds_trigger SERVICE TIMEOUT_S [SERVICE TIMEOUT_S ...]   (SERVICE: /trifuse/reset)
// Prints one JSON line per call: {"service", "success", "message", "seconds"}.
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
#include <string>
#include <thread>

using namespace eprosima::fastdds::dds;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::rtps::WriteParams;

struct Reply {
    bool success = false;
    std::string message;
};

class RequestType : public TopicDataType {
public:
    RequestType() {
        setName("std_srvs::srv::dds_::Trigger_Request_");
        m_typeSize = 8;
        m_isGetKeyDefined = false;
    }
    bool serialize(void*, SerializedPayload_t* p) override {
        FastBuffer fb(reinterpret_cast<char*>(p->data), p->max_size);
        Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
        c.serialize_encapsulation();
        c << static_cast<uint8_t>(0);  // structure_needs_at_least_one_member
        p->length = static_cast<uint32_t>(c.getSerializedDataLength());
        return true;
    }
    bool deserialize(SerializedPayload_t*, void*) override { return false; }
    std::function<uint32_t()> getSerializedSizeProvider(void*) override { return [] { return 8u; }; }
    void* createData() override { return new uint8_t(0); }
    void deleteData(void* d) override { delete static_cast<uint8_t*>(d); }
    bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

class ReplyType : public TopicDataType {
public:
    ReplyType() {
        setName("std_srvs::srv::dds_::Trigger_Response_");
        m_typeSize = 4096;
        m_isGetKeyDefined = false;
    }
    bool serialize(void*, SerializedPayload_t*) override { return false; }
    bool deserialize(SerializedPayload_t* p, void* data) override {
        Reply& r = *static_cast<Reply*>(data);
        FastBuffer fb(reinterpret_cast<char*>(p->data), p->length);
        Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
        try {
            c.read_encapsulation();
            c >> r.success >> r.message;
        } catch (...) {
            return false;
        }
        return true;
    }
    std::function<uint32_t()> getSerializedSizeProvider(void*) override { return [] { return 4096u; }; }
    void* createData() override { return new Reply(); }
    void deleteData(void* d) override { delete static_cast<Reply*>(d); }
    bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

int main(int argc, char** argv) {
    auto* dp = DomainParticipantFactory::get_instance()->create_participant(0, PARTICIPANT_QOS_DEFAULT);
    if (!dp) return 3;
    TypeSupport(new RequestType()).register_type(dp);
    TypeSupport(new ReplyType()).register_type(dp);
    Publisher* pub = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    DataWriterQos wq = DATAWRITER_QOS_DEFAULT;  // reliable, volatile
    wq.history().kind = KEEP_LAST_HISTORY_QOS;
    wq.history().depth = 10;
    DataReaderQos rq = DATAREADER_QOS_DEFAULT;
    rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
    rq.history().kind = KEEP_LAST_HISTORY_QOS;
    rq.history().depth = 10;
    for (int i = 1; i + 1 < argc; i += 2) {
        std::string service = argv[i];
        double timeout = std::atof(argv[i + 1]);
        Topic* tq = dp->create_topic("rq" + service + "Request", "std_srvs::srv::dds_::Trigger_Request_", TOPIC_QOS_DEFAULT);
        Topic* tr = dp->create_topic("rr" + service + "Reply", "std_srvs::srv::dds_::Trigger_Response_", TOPIC_QOS_DEFAULT);
        DataWriter* w = pub->create_datawriter(tq, wq);
        DataReader* r = sub->create_datareader(tr, rq);
        auto start = std::chrono::steady_clock::now();
        auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
        bool done = false;
        double next_send = 0;
        std::vector<eprosima::fastrtps::rtps::SequenceNumber_t> sent;
        while (!done && elapsed() < timeout) {
            // Resend until discovery has matched the server (earlier requests are lost).
            if (elapsed() >= next_send) {
                WriteParams wp;
                wp.related_sample_identity().writer_guid() = r->guid();
                uint8_t req = 0;
                if (w->write(&req, wp)) sent.push_back(wp.sample_identity().sequence_number());
                next_send = elapsed() + 1.0;
            }
            Reply rep;
            SampleInfo info;
            while (r->take_next_sample(&rep, &info) == ReturnCode_t::RETCODE_OK) {
                if (!info.valid_data) continue;
                auto& rel = info.related_sample_identity;
                bool ours = rel.writer_guid() == w->guid() || rel.writer_guid() == r->guid();
                bool our_seq = false;
                for (auto& s : sent) our_seq |= rel.sequence_number() == s;
                if (ours && our_seq) {
                    std::printf("{\"service\": \"%s\", \"success\": %s, \"message\": \"%s\", \"seconds\": %.3f}\n",
                                service.c_str(), rep.success ? "true" : "false", rep.message.c_str(), elapsed());
                    std::fflush(stdout);
                    done = true;
                    break;
                }
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        if (!done) {
            std::printf("{\"service\": \"%s\", \"error\": \"no reply\"}\n", service.c_str());
            return 1;
        }
    }
    dp->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(dp);
    return 0;
}
