// Shared by the Fast DDS service clients (fastdds_trigger.cpp, fastdds_params.cpp):
// a service client on rmw_fastrtps's request/reply mapping (the "Enhanced" RPC-over-DDS
// mapping). The request payload is the bare request; its related_sample_identity
// carries the client's reply-reader GUID (as rmw_fastrtps's rmw_send_request sets it);
// the server answers with related_sample_identity = the request's sample identity,
// which the client matches (rmw_fastrtps accepts the request writer's or the reply
// reader's GUID there). Payloads pass through as raw CDR.
#pragma once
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

#include "fastdds_security.hpp"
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

// Reliable, keep-last-10 writer and reader QoS of a service client.
inline DataWriterQos client_writer_qos() {
    DataWriterQos q = DATAWRITER_QOS_DEFAULT;  // reliable, volatile
    q.history().kind = KEEP_LAST_HISTORY_QOS;
    q.history().depth = 10;
    return q;
}

inline DataReaderQos client_reader_qos() {
    DataReaderQos q = DATAREADER_QOS_DEFAULT;
    q.reliability().kind = RELIABLE_RELIABILITY_QOS;
    q.history().kind = KEEP_LAST_HISTORY_QOS;
    q.history().depth = 10;
    return q;
}

struct Service {
    DataWriter* w;
    DataReader* r;
};

// Sends `req` (resent every second until discovery has matched) and returns the reply
// payload, or an empty one after `timeout` s.
inline std::vector<char> call(Service& sv, const Raw& req, double timeout) {
    if (!sv.w || !sv.r) return {};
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
inline Raw request(const std::function<void(Cdr&)>& fill) {
    std::vector<char> buf(MAX_BYTES);
    FastBuffer fb(buf.data(), buf.size());
    Cdr c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    c.serialize_encapsulation();
    fill(c);
    buf.resize(c.getSerializedDataLength());
    return Raw{buf};
}

// A Cdr reader over a reply payload, past its encapsulation.
struct ReplyReader {
    std::vector<char> bytes;
    FastBuffer fb;
    Cdr c;
    explicit ReplyReader(std::vector<char> b)
        : bytes(std::move(b)), fb(bytes.data(), bytes.size()), c(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR) {
        c.read_encapsulation();
    }
};

// The client of service SERVICE (e.g. /trifuse/reset) with DDS types TYPE_Request_ and
// TYPE_Response_ (e.g. std_srvs::srv::dds_::Trigger).
inline Service make_service(DomainParticipant* dp, Publisher* pub, Subscriber* sub, const std::string& service,
                            const std::string& type) {
    TypeSupport(new RawType(type + "_Request_")).register_type(dp);
    TypeSupport(new RawType(type + "_Response_")).register_type(dp);
    Topic* tq = dp->create_topic("rq" + service + "Request", type + "_Request_", TOPIC_QOS_DEFAULT);
    Topic* tr = dp->create_topic("rr" + service + "Reply", type + "_Response_", TOPIC_QOS_DEFAULT);
    Service sv{pub->create_datawriter(tq, client_writer_qos()), sub->create_datareader(tr, client_reader_qos())};
    // Under SROS2 the peer's own access control refuses endpoints its permissions do
    // not grant: then every call gets no reply.
    if (!sv.w || !sv.r) std::fprintf(stderr, "refused: %s (no permission)\n", service.c_str());
    return sv;
}
