// Cyclone DDS C subscriber (Debian's cyclonedds 0.10.2, the version rmw_cyclonedds
// builds on), for SROS2: receives imu/data with sensor-data QoS and writes one JSON line
// per message in cyclone_sub.py's format, so check_bag.py compares it with the bag.
// Security comes from the Cyclone configuration (CYCLONEDDS_URI, written by the test
// with the <Security> section rmw_cyclonedds writes from an enclave).
//
// build: idlc -l c cyclone_imu.idl && cc cyclone_sec_sub.c cyclone_imu.c -lddsc -o cyclone_sec_sub
// usage: cyclone_sec_sub OUT.jsonl SECONDS   (prints "ready", then "received N")
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "cyclone_imu.h"

static void list(FILE* f, const char* name, const double* v, int n) {
    fprintf(f, ", \"%s\": [", name);
    for (int i = 0; i < n; ++i) fprintf(f, "%s%.17g", i ? ", " : "", v[i]);
    fprintf(f, "]");
}

static long long now_ns(clockid_t c) {
    struct timespec t;
    clock_gettime(c, &t);
    return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}

int main(int argc, char** argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: cyclone_sec_sub OUT.jsonl SECONDS\n");
        return 2;
    }
    FILE* out = fopen(argv[1], "w");
    if (!out) return 2;
    double seconds = atof(argv[2]);
    dds_entity_t dp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
    if (dp < 0) {
        fprintf(stderr, "participant: %s\n", dds_strretcode(dp));
        return 3;
    }
    dds_entity_t topic =
        dds_create_topic(dp, &sensor_msgs_msg_dds__Imu__desc, "rt/imu/data", NULL, NULL);
    if (topic < 0) {
        fprintf(stderr, "topic: %s\n", dds_strretcode(topic));
        return 4;
    }
    dds_qos_t* q = dds_create_qos();
    // SensorDataQoS: best effort, volatile, keep last 5.
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
    dds_entity_t reader = dds_create_reader(dp, topic, q, NULL);
    dds_delete_qos(q);
    if (reader < 0) {
        fprintf(stderr, "reader: %s\n", dds_strretcode(reader));
        return 5;
    }
    printf("ready\n");
    fflush(stdout);
    long long end = now_ns(CLOCK_MONOTONIC) + (long long)(seconds * 1e9);
    long n = 0;
    sensor_msgs_msg_dds__Imu_* sample = sensor_msgs_msg_dds__Imu___alloc();
    void* samples[1] = {sample};
    dds_sample_info_t info[1];
    while (now_ns(CLOCK_MONOTONIC) < end) {
        int got = dds_take(reader, samples, info, 1, 1);
        if (got <= 0) {
            dds_sleepfor(DDS_MSECS(2));
            continue;
        }
        if (!info[0].valid_data) continue;
        const sensor_msgs_msg_dds__Imu_* m = sample;
        fprintf(out, "{\"topic\": \"imu/data\", \"sec\": %d, \"nanosec\": %u, \"frame_id\": \"%s\", \"recv_ns\": %lld",
                m->header.stamp.sec, m->header.stamp.nanosec, m->header.frame_id,
                now_ns(CLOCK_REALTIME));
        double o[4] = {m->orientation.x, m->orientation.y, m->orientation.z, m->orientation.w};
        double w[3] = {m->angular_velocity.x, m->angular_velocity.y, m->angular_velocity.z};
        double a[3] = {m->linear_acceleration.x, m->linear_acceleration.y, m->linear_acceleration.z};
        list(out, "orientation", o, 4);
        list(out, "orientation_covariance", m->orientation_covariance, 9);
        list(out, "angular_velocity", w, 3);
        list(out, "angular_velocity_covariance", m->angular_velocity_covariance, 9);
        list(out, "linear_acceleration", a, 3);
        list(out, "linear_acceleration_covariance", m->linear_acceleration_covariance, 9);
        fprintf(out, "}\n");
        ++n;
    }
    fclose(out);
    printf("received %ld\n", n);
    fflush(stdout);
    sensor_msgs_msg_dds__Imu__free(sample, DDS_FREE_ALL);
    dds_delete(dp);
    return 0;
}
