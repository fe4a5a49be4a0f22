"""ATI Net F/T over RDT (UDP): the protocol, a loopback sensor simulator and the node's
parameters. No rclpy here (the node is ``ltsc_ftsensor_sim.netft_rdt_node``)."""
