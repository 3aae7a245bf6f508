// SROS2 for the Fast DDS peers, as rmw_fastrtps configures it: with
// ROS_SECURITY_ENABLE=true the enclave directory <ROS_SECURITY_KEYSTORE>/enclaves/<enclave>
// (ROS_SECURITY_ENCLAVE_OVERRIDE, "/" by default) gives the participant the builtin
// plugins' properties (DDS Security 1.1, sec. 9; Fast DDS "Security" documentation).
// Without it the participant is the default one.
#pragma once
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>

inline eprosima::fastdds::dds::DomainParticipantQos peer_participant_qos() {
    using namespace eprosima::fastdds::dds;
    DomainParticipantQos q = PARTICIPANT_QOS_DEFAULT;
    const char* enable = std::getenv("ROS_SECURITY_ENABLE");
    if (!enable || std::string(enable) != "true") return q;
    const char* ks = std::getenv("ROS_SECURITY_KEYSTORE");
    const char* enc = std::getenv("ROS_SECURITY_ENCLAVE_OVERRIDE");
    if (!ks) {
        std::fprintf(stderr, "ROS_SECURITY_ENABLE=true without ROS_SECURITY_KEYSTORE\n");
        std::exit(5);
    }
    std::string e = enc ? enc : "/";
    std::string dir = std::string("file://") + ks + "/enclaves" + (e == "/" ? "" : e) + "/";
    auto& p = q.properties().properties();
    p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
    p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", dir + "identity_ca.cert.pem");
    p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", dir + "cert.pem");
    p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", dir + "key.pem");
    p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
    p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca",
                   dir + "permissions_ca.cert.pem");
    p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", dir + "governance.p7s");
    p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", dir + "permissions.p7s");
    p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
    return q;
}
