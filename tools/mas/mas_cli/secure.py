"""A secure lab bus (docs/secure-bus.md): one certificate authority, one certificate per component
with its common name, and the matching Zenoh JSON5 configs: mutual TLS everywhere, and access
control on the state server's session, which every other component connects to.

`epuck-mas certs --out DIR --robots 1,2,3` writes, into DIR:
- ca.pem, ca.key: the lab's authority (keep ca.key off the robots' machines);
- <component>.pem, <component>.key: state_server, tracking_bridge, epuck-mas (the tool's own
  sessions), viewer (the live view, read-only) and agent_host_<id> per robot, each with the
  common name common_name() gives;
- <component>.json5: that component's Zenoh config. `epuck-mas sim --zenoh-config DIR` and a lab
  file's `[zenoh] config = "DIR"` give each component its own.
`epuck-mas zenoh-configs DIR` writes the configs again (another host, port or prefix) over the
certificates already there.

The rules (access_control in state_server.json5, default deny) follow protocol/bus.md's key space:
an agent host may publish only its own robot's keys and read poses, the map and run events; poses
and tracking only from the bridge; maps and run events only from the state server (and run events
from the tool, which aborts and reports dropped robots). An agent host's escape and camera-off
events go on its own `event/agent/<id>`, read by the state server, the tool and the viewer.
Observation acknowledgements (`ack/obs/<id>`) come only from the state server, and only robot
<id>'s host (and the viewer) is sent them. Certificates are made with the
`cryptography` package (ECDSA P-256, PKCS#8 keys, which Zenoh's TLS link loads)."""
from __future__ import annotations

import datetime
import ipaddress
import json
import os
import sys

SERVER = "state_server"
BRIDGE = "tracking_bridge"
TOOL = "epuck-mas"
VIEWER = "viewer"          # the live view (`--view`): reads everything, publishes nothing


def agent(robot_id: int) -> str:
    return f"agent_host_{robot_id}"


def common_name(component: str) -> str:
    """The certificate common name of a component (what the access rules match)."""
    if component.startswith("agent_host_"):
        return "agent-host-" + component[len("agent_host_"):]
    return {SERVER: "state-server", BRIDGE: "tracking-bridge", TOOL: "epuck-mas", VIEWER: "viewer"}[component]


def components(robots: list[int]) -> list[str]:
    return [SERVER, BRIDGE, TOOL, VIEWER, *(agent(r) for r in robots)]


def parse_robots(text: str) -> list[int]:
    try:
        ids = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ValueError(f"--robots must be robot ids separated by commas (1,2,3), got {text!r}") from None
    if not ids or any(not 0 <= i < 0xFFFF for i in ids) or len(set(ids)) != len(ids):
        raise ValueError(f"--robots must be distinct robot ids 0..65534, got {text!r}")
    return ids


# ---- certificates -------------------------------------------------------------------------

def _write(path: str, data: bytes, private: bool = False) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if private else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _san(hosts: list[str]):
    from cryptography import x509
    names = []
    for h in hosts:
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            names.append(x509.DNSName(h))
    return x509.SubjectAlternativeName(names)


def make_certs(out: str, robots: list[int], server_hosts: list[str], days: int = 365) -> list[str]:
    """Write the CA and one key and certificate per component into `out`; return the paths.
    The state server's certificate names every host clients may connect to (server_hosts, plus
    localhost and 127.0.0.1)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    os.makedirs(out, exist_ok=True)
    now = datetime.datetime.now(datetime.timezone.utc) - datetime.timedelta(minutes=5)   # clock skew
    until = now + datetime.timedelta(days=days)

    def pem_key(key) -> bytes:
        return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                 serialization.NoEncryption())

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "epuck-mas lab CA")])
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name)
          .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
          .not_valid_before(now).not_valid_after(until)
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False, key_encipherment=False,
                                       data_encipherment=False, key_agreement=False, key_cert_sign=True,
                                       crl_sign=True, encipher_only=False, decipher_only=False), critical=True)
          .add_extension(x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key()), critical=False)
          .sign(ca_key, hashes.SHA256()))
    paths = [os.path.join(out, "ca.pem"), os.path.join(out, "ca.key")]
    _write(paths[0], ca.public_bytes(serialization.Encoding.PEM))
    _write(paths[1], pem_key(ca_key), private=True)

    hosts = list(dict.fromkeys([*server_hosts, "localhost", "127.0.0.1"]))
    for comp in components(robots):
        key = ec.generate_private_key(ec.SECP256R1())
        b = (x509.CertificateBuilder()
             .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name(comp))]))
             .issuer_name(ca_name).public_key(key.public_key()).serial_number(x509.random_serial_number())
             .not_valid_before(now).not_valid_after(until)
             .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
             .add_extension(x509.KeyUsage(digital_signature=True, content_commitment=False, key_encipherment=False,
                                          data_encipherment=False, key_agreement=False, key_cert_sign=False,
                                          crl_sign=False, encipher_only=False, decipher_only=False), critical=True)
             .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.CLIENT_AUTH, ExtendedKeyUsageOID.SERVER_AUTH]),
                            critical=False)
             .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False))
        # Only the listening state server is checked by name; the others are known by their CN.
        b = b.add_extension(_san(hosts if comp == SERVER else [common_name(comp)]), critical=False)
        cert = b.sign(ca_key, hashes.SHA256())
        pem, kp = os.path.join(out, f"{comp}.pem"), os.path.join(out, f"{comp}.key")
        _write(pem, cert.public_bytes(serialization.Encoding.PEM))
        _write(kp, pem_key(key), private=True)
        paths += [pem, kp]
    return paths


# ---- Zenoh configs ------------------------------------------------------------------------

def _rule(rid: str, messages: list[str], flows: list[str], keys: list[str]) -> dict:
    return {"id": rid, "messages": messages, "flows": flows, "permission": "allow", "key_exprs": keys}


def access_control(robots: list[int], prefix: str = "mas") -> dict:
    """The `access_control` section of the state server's config (Zenoh 1.x: subjects by
    certificate common name, rules, policies; everything not allowed is denied). Ingress is what
    a connected component sends to the state server's session, egress what it is sent."""
    p = prefix
    rules = [
        # Who subscribes to what is not secret: a publisher learns of its subscribers (Zenoh
        # sends nothing to a key nobody is known to subscribe to).
        _rule("see_declarations", ["declare_subscriber", "declare_queryable"], ["egress"], [f"{p}/**"]),
        # The state server's mission clock (protocol/bus.md, Clock offset): anyone may ask it.
        _rule("ask_clock", ["query"], ["ingress"], [f"{p}/clock/server/0"]),
        _rule("clock_answered", ["reply"], ["egress"], [f"{p}/clock/server/0"]),
        # Late joiners: the current map and the last run event, answered by the state server.
        _rule("ask_state", ["query"], ["ingress"], [f"{p}/map/current", f"{p}/event/last"]),
        _rule("state_answered", ["reply"], ["egress"], [f"{p}/map/current", f"{p}/event/last"]),
        _rule("bridge_publishes", ["put"], ["ingress"], [f"{p}/pose/*", f"{p}/tracking/*", f"{p}/heartbeat/bridge/*"]),
        _rule("tool_publishes", ["put"], ["ingress"], [f"{p}/event", f"{p}/heartbeat/cli/*"]),
        _rule("tool_reads", ["declare_subscriber"], ["ingress"],
              [f"{p}/map", f"{p}/event", f"{p}/event/agent/*", f"{p}/telemetry/*"]),
        _rule("tool_receives", ["put"], ["egress"],
              [f"{p}/map", f"{p}/event", f"{p}/event/agent/*", f"{p}/telemetry/*"]),
        _rule("viewer_reads", ["declare_subscriber"], ["ingress"], [f"{p}/**"]),
        _rule("viewer_receives", ["put"], ["egress"], [f"{p}/**"]),
        _rule("agents_read", ["declare_subscriber"], ["ingress"], [f"{p}/pose/*", f"{p}/map", f"{p}/event"]),
        _rule("agents_receive", ["put"], ["egress"], [f"{p}/pose/*", f"{p}/map", f"{p}/event"]),
    ]
    common = ["see_declarations", "ask_clock", "clock_answered"]
    subjects = [{"id": "bridge", "cert_common_names": [common_name(BRIDGE)]},
                {"id": "tool", "cert_common_names": [common_name(TOOL)]},
                {"id": "viewer", "cert_common_names": [common_name(VIEWER)]}]
    policies = [{"id": "bridge", "subjects": ["bridge"], "rules": [*common, "bridge_publishes"]},
                {"id": "tool", "subjects": ["tool"],
                 "rules": [*common, "ask_state", "state_answered", "tool_publishes", "tool_reads", "tool_receives"]},
                {"id": "viewer", "subjects": ["viewer"],
                 "rules": [*common, "ask_state", "state_answered", "viewer_reads", "viewer_receives"]}]
    for r in robots:
        rules.append(_rule(f"agent_{r}_publishes", ["put"], ["ingress"],
                           [f"{p}/obs/{r}", f"{p}/telemetry/{r}", f"{p}/heartbeat/agent/{r}", f"{p}/event/agent/{r}"]))
        # The state server's acknowledgement of robot r's observations: only it publishes one
        # (nobody may put it), and only robot r's host is sent it (and the read-only viewer).
        rules.append(_rule(f"agent_{r}_reads_acks", ["declare_subscriber"], ["ingress"], [f"{p}/ack/obs/{r}"]))
        rules.append(_rule(f"agent_{r}_receives_acks", ["put"], ["egress"], [f"{p}/ack/obs/{r}"]))
        subjects.append({"id": f"agent_{r}", "cert_common_names": [common_name(agent(r))]})
        policies.append({"id": f"agent_{r}", "subjects": [f"agent_{r}"],
                         "rules": [*common, "ask_state", "state_answered", "agents_read", "agents_receive",
                                   f"agent_{r}_publishes", f"agent_{r}_reads_acks", f"agent_{r}_receives_acks"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def zenoh_config(component: str, certs: str, robots: list[int], connect: str, listen: str,
                 prefix: str = "mas") -> dict:
    """One component's Zenoh config: the state server listens (its session is the rendezvous
    every client's traffic goes through, and enforces the rules); the others are clients."""
    certs = os.path.abspath(certs)
    key, pem = os.path.join(certs, f"{component}.key"), os.path.join(certs, f"{component}.pem")
    tls = {"root_ca_certificate": os.path.join(certs, "ca.pem"), "enable_mtls": True}
    cfg: dict = {"scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}
    if component == SERVER:
        cfg["mode"] = "peer"
        cfg["listen"] = {"endpoints": [listen]}
        tls.update(listen_private_key=key, listen_certificate=pem)
        cfg["access_control"] = access_control(robots, prefix)
    else:
        cfg["mode"] = "client"
        cfg["connect"] = {"endpoints": [connect]}
        tls.update(connect_private_key=key, connect_certificate=pem)
    cfg["transport"] = {"link": {"tls": tls}}
    return cfg


def write_configs(certs: str, robots: list[int], host: str, port: int, listen_host: str = "0.0.0.0",
                  prefix: str = "mas", out: str | None = None) -> list[str]:
    """Write <component>.json5 for every component next to its certificate (or into `out`)."""
    out = out or certs
    missing = [f for c in components(robots) for f in (f"{c}.pem", f"{c}.key")
               if not os.path.isfile(os.path.join(certs, f))]
    if not os.path.isfile(os.path.join(certs, "ca.pem")):
        missing.insert(0, "ca.pem")
    if missing:
        raise FileNotFoundError(f"{certs}: no {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''} "
                                f"(make them with `epuck-mas certs`)")
    os.makedirs(out, exist_ok=True)
    connect = f"tls/{host}:{port}"
    listen = f"tls/{listen_host}:{port}"
    paths = []
    for comp in components(robots):
        path = os.path.join(out, f"{comp}.json5")
        with open(path, "w", encoding="utf-8") as f:
            f.write(f"// Zenoh config of {comp} (certificate CN {common_name(comp)}), made by epuck-mas; "
                    f"see docs/secure-bus.md\n")
            json.dump(zenoh_config(comp, certs, robots, connect, listen, prefix), f, indent=2)
            f.write("\n")
        paths.append(path)
    return paths


# ---- the tool's side: which config each component gets ----------------------------------

def config_for(path: str | None, component: str) -> str | None:
    """The Zenoh config file of `component`: `path` itself when it is a file (every component
    shares it), <path>/<component>.json5 when it is a folder made by `epuck-mas certs`."""
    if not path:
        return None
    return os.path.join(path, f"{component}.json5") if os.path.isdir(path) else path


def check_configs(path: str, robots: list[int], prefix: str | None = None) -> None:
    """Every component's config exists and Zenoh accepts it, and the state server's access
    rules (if any) cover `prefix`; ValueError naming the component and the file otherwise
    (before anything starts)."""
    import zenoh
    if not os.path.exists(path):
        raise ValueError(f"zenoh config: file or folder not found: {path}")
    for comp in components(robots):
        f = config_for(path, comp)
        if not os.path.isfile(f):
            raise ValueError(f"zenoh config of {comp}: file not found: {f} (make the folder with `epuck-mas certs`)")
        try:
            cfg = zenoh.Config.from_file(f)
        except Exception as e:      # zenoh raises its own error type for a bad file
            raise ValueError(f"zenoh config of {comp}: {f} is not a valid Zenoh config: {e}") from None
        if comp == SERVER and prefix:
            _check_prefix(cfg, f, prefix)
        if not os.path.isdir(path):
            _check_shared(cfg, f)
            return                  # one shared file: checked once


def _check_shared(cfg, path: str) -> None:
    """A file every component shares must not listen on a fixed endpoint: the second component
    would find it in use. (Port 0, a peer's default, is a free port for each.)"""
    mode = json.loads(cfg.get_json("mode") or '"peer"')
    listen = json.loads(cfg.get_json("listen/endpoints") or "[]") or []
    if isinstance(listen, dict):            # mode-dependent: what this file's mode and a peer listen on
        listen = [*(listen.get(mode) or []), *(listen.get("peer") or [])]
    fixed = [e for e in listen if not e.split("?", 1)[0].endswith(":0")]
    if fixed:
        raise ValueError(f"zenoh config: {path} is given to every component and listens on {fixed[0]}: each "
                         f"would listen there. Give a folder with one config per component (`epuck-mas certs`), "
                         f"or a config that only connects (to a router such as zenohd)")


def _check_prefix(cfg, path: str, prefix: str) -> None:
    """Rules made for another key prefix would refuse the whole mission without a word."""
    if json.loads(cfg.get_json("access_control/enabled")) is not True:
        return
    keys = {k for r in json.loads(cfg.get_json("access_control/rules") or "[]") or [] for k in r["key_exprs"]}
    other = sorted(k for k in keys if k.split("/", 1)[0] != prefix)
    if other:
        raise ValueError(f"zenoh config of {SERVER}: the access rules in {path} are for keys such as {other[0]}, "
                         f"not the prefix '{prefix}' of this mission (make the configs with "
                         f"`epuck-mas zenoh-configs --prefix {prefix}`)")


# ---- command line -------------------------------------------------------------------------

def _config_args(p) -> None:
    p.add_argument("--server-host", action="append", default=None, metavar="HOST",
                   help="host name or address clients connect to the state server by (repeatable; the first "
                        "is written into the clients' configs; default localhost)")
    p.add_argument("--port", type=int, default=7447, help="TLS port the state server listens on (default 7447)")
    p.add_argument("--listen-host", default="0.0.0.0",
                   help="address the state server listens on (default 0.0.0.0: every interface)")
    p.add_argument("--prefix", default="mas", help="Zenoh key prefix the rules cover (default mas)")


def add_parsers(sub) -> None:
    c = sub.add_parser("certs", help="make a lab's certificates and Zenoh configs (mutual TLS, access control)",
                       description="Make a certificate authority, one certificate per component (state server, "
                       "tracking bridge, the epuck-mas tool, one agent host per robot) and each component's "
                       "Zenoh config: mutual TLS, and access rules on the state server (docs/secure-bus.md). "
                       "Pass the folder as --zenoh-config DIR (sim) or [zenoh] config = \"DIR\" (lab).")
    c.add_argument("--out", required=True, help="folder to write into (created)")
    c.add_argument("--robots", required=True, help="robot ids, e.g. 1,2,3")
    c.add_argument("--days", type=int, default=365, help="validity of the certificates (default 365)")
    c.add_argument("--force", action="store_true", help="replace certificates already in --out")
    _config_args(c)
    c.set_defaults(func=_cmd_certs)
    z = sub.add_parser("zenoh-configs", help="write the Zenoh configs again for certificates made by certs",
                       description="Write each component's Zenoh config (mutual TLS, access rules) for the "
                       "certificates in DIR, e.g. for another state-server host, port or key prefix.")
    z.add_argument("dir", help="folder made by epuck-mas certs")
    z.add_argument("--robots", required=True, help="robot ids, e.g. 1,2,3")
    _config_args(z)
    z.set_defaults(func=_cmd_configs)


def _checked(args, cmd: str) -> tuple[list[int], list[str]] | None:
    try:
        robots = parse_robots(args.robots)
    except ValueError as e:
        print(f"epuck-mas {cmd}: {e}", file=sys.stderr)
        return None
    if not 1 <= args.port <= 65535:
        print(f"epuck-mas {cmd}: --port must be 1..65535", file=sys.stderr)
        return None
    return robots, args.server_host or ["localhost"]


def _cmd_certs(args) -> int:
    got = _checked(args, "certs")
    if got is None:
        return 2
    robots, hosts = got
    if args.days < 1:
        print("epuck-mas certs: --days must be at least 1", file=sys.stderr)
        return 2
    if os.path.exists(os.path.join(args.out, "ca.pem")) and not args.force:
        print(f"epuck-mas certs: {args.out} already holds a CA (ca.pem); --force replaces it and every "
              f"certificate made from it", file=sys.stderr)
        return 2
    try:
        make_certs(args.out, robots, hosts, args.days)
        paths = write_configs(args.out, robots, hosts[0], args.port, args.listen_host, args.prefix)
    except OSError as e:
        print(f"epuck-mas certs: {args.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    print(f"certificates and Zenoh configs for {', '.join(components(robots))} in {args.out}")
    print(f"  state server listens on tls/{args.listen_host}:{args.port}; clients connect to tls/{hosts[0]}:{args.port}")
    print(f"  use: epuck-mas sim --zenoh-config {args.out}   or in a lab file: [zenoh] config = \"{args.out}\"")
    print(f"  keep {os.path.join(args.out, 'ca.key')} off the robots' machines; {len(paths)} configs written")
    return 0


def _cmd_configs(args) -> int:
    got = _checked(args, "zenoh-configs")
    if got is None:
        return 2
    robots, hosts = got
    try:
        paths = write_configs(args.dir, robots, hosts[0], args.port, args.listen_host, args.prefix)
    except OSError as e:
        print(f"epuck-mas zenoh-configs: {e.strerror or e}" if not isinstance(e, FileNotFoundError)
              else f"epuck-mas zenoh-configs: {e}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0
