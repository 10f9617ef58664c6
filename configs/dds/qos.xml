<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The participant uses UDPv4 only, on one host too. Fast DDS 2.9's shared-memory transport allocates in
  every write (3 times per best-effort SensorSample write, in SharedMemTransport::copy_to_shared_buffer),
  and the control path writes from the real-time loops, which must not allocate; over UDP the same write
  allocates nothing (tests/dds/control_write_alloc_test.cpp). On the 2-core development host UDP loopback
  was also the faster hop (bench/dds_hop_bench.cpp: 28.7 us against 38.9 us one way) at the same CPU.
  qos_shm.xml holds the same entity profiles with Fast DDS's builtin transports (shared memory + UDPv4).

  The QoS profile file of the system (Fast DDS 2.9). Every process loads it and creates its entities
  by profile name; code only overrides what a run decides (partition, domain, peers).

  control_lockstep  sensor and command topics in lockstep: reliable and keep-all, so that no sample of
                    the simulated-time pipeline is ever lost (determinism needs every one).
  control_realtime  sensor and command topics in realtime: best effort, keep-last; a late sample is
                    worth less than the next one.
                    Both control profiles carry a Liveliness lease (AUTOMATIC, 1 s, asserted every 0.2 s by
                    the writer's participant), and the participant's discovery lease is 10 s (announced every
                    second; 3 s made a loaded host drop discovery-server clients): a reader hears when a
                    writer's process is gone within the 10 s (Fast DDS 2.9 holds an AUTOMATIC writer alive
                    while its participant is; amb-rig counts the event for
                    amb-link's command writer). No Deadline QoS: Fast DDS 2.9 restarts a
                    deadline timer on every write and every reception, which wakes its event thread per
                    sample (bench/dds_deadline_bench.cpp: 1.54 times the CPU per sample at 12 kHz with a
                    10 ms deadline), and times it in whole milliseconds; the rig's watchdog measures the same silence as the
                    age of the newest command, in samples, for free.
  log               statuses and link statistics: reliable keep-all; the monitor's log loses nothing.
  log_batch         the log batches (RigLogBatch, ShoreLogBatch, LinkSampleBatch: every per-sample record
                    the monitor logs, 24 steps per message): reliable keep-all, histories sized in batches.
  state             process state and experiment control: reliable, transient-local, last value per key,
                    so that a late joiner sees where everybody is.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>amb_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="amb_participant">
      <rtps>
        <userTransports><transport_id>amb_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <data_writer profile_name="control_lockstep">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>8192</max_samples>
          <max_instances>4</max_instances>
          <max_samples_per_instance>2048</max_samples_per_instance>
          <allocated_samples>1024</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period>
        </liveliness>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>5</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="control_lockstep">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>8192</max_samples>
          <max_instances>4</max_instances>
          <max_samples_per_instance>2048</max_samples_per_instance>
          <allocated_samples>1024</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
        </liveliness>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="control_realtime">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>200000000</nanosec></announcement_period>
        </liveliness>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="control_realtime">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec></lease_duration>
        </liveliness>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="log">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>32768</max_samples>
          <max_instances>4</max_instances>
          <max_samples_per_instance>8192</max_samples_per_instance>
          <allocated_samples>2048</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>5</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="log">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>4</max_instances>
          <max_samples_per_instance>16384</max_samples_per_instance>
          <allocated_samples>4096</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <!-- log_batch: the log batches of the monitor's per-sample streams (RigLogBatch, ShoreLogBatch,
         LinkSampleBatch: up to ~20 kB each, one per 2 ms per producer). Reliable keep-all like "log", but
         the histories preallocate 64 batches instead of the 2048 / 4096 samples "log" preallocates for its
         ~100 B samples (that would be ~110 MiB in the monitor); they grow on demand up to the limits
         (1024 batches per rig = 2 s of a producer behind at the writer, 2048 at the reader). -->
    <data_writer profile_name="log_batch">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>4</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>5</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="log_batch">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>8192</max_samples>
          <max_instances>4</max_instances>
          <max_samples_per_instance>2048</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="state">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="state">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>
  </profiles>
</dds>
