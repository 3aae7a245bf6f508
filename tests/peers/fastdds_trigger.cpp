// A std_srvs/Trigger client on Fast DDS speaking rmw_fastrtps's request/reply mapping
// (fastdds_rpc.hpp).
//
// build: g++ -std=c++17 -O1 fastdds_trigger.cpp -lfastrtps -lfastcdr -o fastdds_trigger
// usage: fastdds_trigger SERVICE TIMEOUT_S [SERVICE TIMEOUT_S ...]   (SERVICE: /trifuse/reset)
// Prints one JSON line per call: {"service", "success", "message", "seconds"}.
#include "fastdds_rpc.hpp"

#include <cstdio>

int main(int argc, char** argv) {
    auto* dp = DomainParticipantFactory::get_instance()->create_participant(0, peer_participant_qos());
    if (!dp) return 3;
    Publisher* pub = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    // The request is an empty structure: one placeholder byte.
    Raw req = request([](Cdr& c) { c << static_cast<uint8_t>(0); });
    for (int i = 1; i + 1 < argc; i += 2) {
        std::string service = argv[i];
        double timeout = std::atof(argv[i + 1]);
        Service sv = make_service(dp, pub, sub, service, "std_srvs::srv::dds_::Trigger");
        auto start = std::chrono::steady_clock::now();
        auto rep = call(sv, req, timeout);
        double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        bool success = false;
        std::string message;
        bool parsed = false;
        if (!rep.empty()) {
            try {
                ReplyReader rr(std::move(rep));
                rr.c >> success >> message;
                parsed = true;
            } catch (...) {
            }
        }
        if (!parsed) {
            std::printf("{\"service\": \"%s\", \"error\": \"no reply\"}\n", service.c_str());
            std::fflush(stdout);
            // Deleted before exit: Fast DDS 2.9's security plugins crash in the exit
            // handlers otherwise (OpenSSL is torn down first).
            dp->delete_contained_entities();
            DomainParticipantFactory::get_instance()->delete_participant(dp);
            return 1;
        }
        std::printf("{\"service\": \"%s\", \"success\": %s, \"message\": \"%s\", \"seconds\": %.3f}\n",
                    service.c_str(), success ? "true" : "false", message.c_str(), seconds);
        std::fflush(stdout);
    }
    dp->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(dp);
    return 0;
}
