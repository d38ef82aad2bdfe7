<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant profile of the rrcsim graph (a graph on one host).
     Every rrcsim node sets it for its own process (rrc_ros.ros_main.run_node, before rclpy.init,
     through FASTRTPS_DEFAULT_PROFILES_FILE unless one is set already), and so do the tests for
     their probes: rmw_fastrtps takes it as the base of every participant it creates, then
     applies ROS's own settings (domain, discovery range, QoS from the code).

     leaseAnnouncement: how often a participant announces itself (Fast DDS's default: 3 s).
     A participant that starts after another learns of it at the other's next announcement,
     so a node started beside a running graph waited 0-3 s (measured 0-2.5 s here) before it
     saw its peers; at 0.25 s start-up is no longer decided by that wait. The cost is one small
     UDP datagram a participant to each localhost peer port every 0.25 s.

     leaseDuration: how long peers keep a participant that has stopped announcing itself
     (Fast DDS's default: 20 s). A killed node's publishers leave its peers' graph when it ends:
     that is how the plant tells a dead controller, which is a fault, from a slow one, which it
     waits for (docs/interface.md), and asks nothing of the controller's QoS. 3 s is twelve
     announcements: far longer than any stall of Fast DDS's own threads on a loaded host, short
     enough that a killed controller is named within seconds. A controller that does not use this
     profile keeps Fast DDS's 20 s.
     Transports stay Fast DDS's defaults (shared memory between processes of this host, UDP
     beside it), so a peer on another DDS implementation or host still matches. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="rrcsim_localhost_graph" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>3</sec>
              <nanosec>0</nanosec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
