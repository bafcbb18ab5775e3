# The default placement of Tandem's services on hosts, for `tandem run --hosts deploy/hosts.yaml`:
# a ground station, a flight computer, one computer per quadrotor and a simulator. On one
# machine each host is a network namespace with the address given here, joined to the others
# through a bridge (docs/deployment.md). The addresses are from 198.18.0.0/15, the
# benchmarking range that no real network routes.
network: 198.18.0.0/24
# multicast: DDS discovery by multicast on the hosts' network (the vendors' default);
# peers: unicast discovery to every host's address, for networks without multicast.
discovery: multicast
hosts:
  ground: {address: 198.18.0.10, services: [force-bridge, admittance]}
  flight: {address: 198.18.0.20, services: [position-ctrl, attitude-ctrl, allocator]}
  uav-1:  {address: 198.18.0.31, services: [agent-1]}
  uav-2:  {address: 198.18.0.32, services: [agent-2]}
  sim:    {address: 198.18.0.40, services: [plant]}
