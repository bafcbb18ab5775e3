"""tandem keystore create DIR / add-service DIR NAME / check PATH: the files DDS Security needs.

A keystore holds one CA (ECDSA P-256, made with openssl) that is both the identity CA and the
permissions CA, one signed governance document for every domain, and one enclave per service:

    DIR/ca.cert.pem              the CA certificate (public)
    DIR/private/ca.key.pem       the CA key (keep it off the machines that run the services)
    DIR/governance.xml, .p7s     discovery, liveliness and data ENCRYPTed, no unauthenticated
    DIR/enclaves/NAME/           what the participant of service NAME loads:
        cert.pem, key.pem        its identity (CN=NAME,O=Tandem), signed by the CA
        permissions.xml, .p7s    exactly the topics it publishes and subscribes to, signed
        grant.json               the same grant, read back by `tandem run --secure`
        identity_ca.cert.pem, permissions_ca.cert.pem, governance.p7s  -> links to the above

The grants are derived from the compose file's x-tandem blocks (publishes, subscribes, and the
top-level x-tandem.every-service), the description the runner starts the services from; see
docs/security.md. The names of the files a participant loads are common/bus/enclave_files.txt,
which the bus reads too.

`check` says why a vendor would refuse an enclave: an identity certificate out of its validity
or not signed by the identity CA, a permissions grant out of its validity, a document not
signed by the permissions CA. `tandem run --secure` runs it on every enclave before it starts
anything, and a service that a vendor refused names it."""

import datetime
import json
import os
import re
import shutil
import subprocess
import tempfile

from . import paths
from .command import Subcommand
from .compose import load_topic_grants
from .errors import TandemError, UsageError

ORGANIZATION = "Tandem"
DEFAULT_DAYS = 365
# Every domain id Cyclone DDS accepts in a governance or permissions document (its parser
# refuses 231 and 232, which the RTPS port mapping would allow): a keystore is not tied to one
# domain.
DOMAIN_MIN, DOMAIN_MAX = 0, 230
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_TOPIC = re.compile(r"^[A-Za-z_/][A-Za-z0-9_/]*$")

DESCRIPTION = """\
create DIR: a new keystore (CA, governance, one enclave per service of the compose file).
add-service DIR NAME: (re)issue the identity and permissions of one service, from its
x-tandem block in the compose file, or from --publishes/--subscribes for a participant that
is not a compose service. Re-running add-service on an existing service rotates its key and
certificate. check PATH: what is wrong with the enclave PATH, or with every enclave of the
keystore PATH (exit 1 if anything is). Everything is signed by the keystore's CA; see
docs/security.md."""

ENCLAVE_LAYOUT = os.path.join(paths.REPO_DIR, "common", "bus", "enclave_files.txt")


def enclave_files():
    """{role: file name} of what a participant loads from its enclave, from
    common/bus/enclave_files.txt (identity_ca, identity_certificate, private_key,
    permissions_ca, governance, permissions)."""
    layout = {}
    with open(ENCLAVE_LAYOUT, encoding="utf-8") as handle:
        for number, line in enumerate(handle, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split()
            if len(parts) != 2:
                raise KeystoreError(f"{ENCLAVE_LAYOUT}:{number}: {line!r}: expected 'role file-name'")
            layout[parts[0]] = parts[1]
    return layout


class KeystoreError(TandemError):
    """openssl failed, or the keystore is not what it should be (exit code 1)."""


# ------------------------------------------------------------------ openssl


def _run_openssl(*args, cwd=None, stdin=None):
    try:
        return subprocess.run(["openssl", *args], capture_output=True, text=True, cwd=cwd,
                              input=stdin)
    except FileNotFoundError:
        raise KeystoreError("openssl is not installed (apt-get install openssl; "
                            "tools/install-deps.sh does it)") from None


def _openssl(*args, cwd=None, stdin=None):
    result = _run_openssl(*args, cwd=cwd, stdin=stdin)
    if result.returncode != 0:
        raise KeystoreError(f"openssl {args[0]} failed: {result.stderr.strip()}")
    return result.stdout


def _timestamp(moment):
    """openssl ca's date format: YYYYMMDDHHMMSSZ (UTC)."""
    return moment.astimezone(datetime.timezone.utc).strftime("%Y%m%d%H%M%SZ")


def _iso(moment):
    return moment.astimezone(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def parse_time(text, option):
    """An ISO 8601 date or date-time (UTC unless it says otherwise)."""
    try:
        moment = datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise UsageError(f"{option} {text!r}: expected an ISO date such as 2030-01-31 or "
                         f"2030-01-31T12:00:00Z") from None
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=datetime.timezone.utc)
    return moment


def _validity(not_after):
    """(not_before, not_after): from an hour ago (clock skew between machines), and always
    before not_after, so that an already expired validity can be made on purpose."""
    now = datetime.datetime.now(datetime.timezone.utc)
    not_before = now - datetime.timedelta(hours=1)
    if not_after <= not_before:
        not_before = not_after - datetime.timedelta(days=1)
    return not_before, not_after


def _new_key(path):
    _openssl("genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256",
             "-out", path)
    os.chmod(path, 0o600)


_CA_CONFIG = """\
[ca]
default_ca = tandem
[tandem]
database = {db}/index.txt
new_certs_dir = {db}
serial = {db}/serial
default_md = sha256
policy = anything
unique_subject = no
preserve = yes
copy_extensions = none
[anything]
organizationName = optional
commonName = supplied
[identity]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
"""


def _sign_identity(root, subject, key_path, cert_path, not_after):
    """An identity certificate for key_path, signed by the keystore's CA with `openssl ca`
    (which, unlike `openssl x509 -req` in OpenSSL 3.0, takes explicit start and end dates)."""
    not_before, not_after = _validity(not_after)
    with tempfile.TemporaryDirectory(prefix="tandem-ca-") as db:
        with open(os.path.join(db, "index.txt"), "w", encoding="utf-8"):
            pass
        with open(os.path.join(db, "serial"), "w", encoding="utf-8") as handle:
            handle.write(os.urandom(8).hex() + "\n")
        config = os.path.join(db, "ca.cnf")
        with open(config, "w", encoding="utf-8") as handle:
            handle.write(_CA_CONFIG.format(db=db))
        csr = os.path.join(db, "req.csr")
        _openssl("req", "-new", "-key", key_path, "-subj", subject, "-out", csr)
        _openssl("ca", "-batch", "-config", config, "-extensions", "identity", "-notext",
                 "-cert", os.path.join(root, "ca.cert.pem"),
                 "-keyfile", os.path.join(root, "private", "ca.key.pem"),
                 "-startdate", _timestamp(not_before), "-enddate", _timestamp(not_after),
                 "-in", csr, "-out", cert_path)


def subject_rfc2253(cert_path):
    """The subject as DDS Security compares it: RFC 2253 order (CN=...,O=...)."""
    text = _openssl("x509", "-in", cert_path, "-noout", "-subject", "-nameopt", "RFC2253")
    return text.strip().removeprefix("subject=").strip()


def _smime_sign(root, xml_path, p7s_path):
    _openssl("smime", "-sign", "-in", xml_path, "-text", "-out", p7s_path,
             "-signer", os.path.join(root, "ca.cert.pem"),
             "-inkey", os.path.join(root, "private", "ca.key.pem"))


# ------------------------------------------------------------------ documents


def governance_xml():
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Tandem governance: only participants with an identity from this keystore's CA take part;
     discovery, liveliness and every topic's data are encrypted. Generated by tandem keystore. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>{DOMAIN_MIN}</min><max>{DOMAIN_MAX}</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""


def _topics_xml(kind, topics, indent):
    if not topics:
        return ""
    inner = "".join(f"{indent}    <topic>{topic}</topic>\n" for topic in topics)
    return (f"{indent}<{kind}>\n{indent}  <topics>\n{inner}{indent}  </topics>\n"
            f"{indent}</{kind}>\n")


def permissions_xml(name, subject, publishes, subscribes, not_before, not_after):
    pad = " " * 8
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Permissions of {name}: exactly the topics its x-tandem block lists; everything else is
     denied. Generated by tandem keystore from the compose file; do not edit (re-run
     `tandem keystore add-service`). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{name}">
      <subject_name>{subject}</subject_name>
      <validity>
        <not_before>{_iso(not_before)}</not_before>
        <not_after>{_iso(not_after)}</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>{DOMAIN_MIN}</min><max>{DOMAIN_MAX}</max></id_range></domains>
{_topics_xml("publish", publishes, pad)}{_topics_xml("subscribe", subscribes, pad)}      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"""


# ------------------------------------------------------------------ keystore operations


def _link(target, link):
    if os.path.lexists(link):
        os.remove(link)
    os.symlink(target, link)


def _check_name(name):
    if not _NAME.match(name):
        raise UsageError(f"service name {name!r}: expected letters, digits, '.', '_' or '-', "
                         f"starting with a letter or digit")


def _check_topics(topics, option):
    for topic in topics:
        if not _TOPIC.match(topic):
            raise UsageError(f"{option} {topic!r}: expected a topic name such as "
                             f"tandem/human_wrench (letters, digits, '_' and '/')")


def _check_keystore(root):
    for needed in ("ca.cert.pem", os.path.join("private", "ca.key.pem"), "governance.p7s"):
        if not os.path.isfile(os.path.join(root, needed)):
            raise UsageError(f"keystore {root!r}: no {needed}: expected a directory made by "
                             f"'tandem keystore create'")


def create(root, days):
    if os.path.exists(root) and os.listdir(root):
        raise UsageError(f"keystore directory {root!r} exists and is not empty: expected a new "
                         f"or empty directory (to rotate one service, use add-service)")
    os.makedirs(os.path.join(root, "private"), exist_ok=True)
    os.makedirs(os.path.join(root, "enclaves"), exist_ok=True)
    os.chmod(os.path.join(root, "private"), 0o700)
    key = os.path.join(root, "private", "ca.key.pem")
    _new_key(key)
    # The CA outlives the identities it signs, so rotating a service never needs a new CA.
    _openssl("req", "-new", "-x509", "-key", key, "-sha256", "-days", str(days * 10),
             "-subj", f"/O={ORGANIZATION}/CN={ORGANIZATION} CA",
             "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign,digitalSignature",
             "-out", os.path.join(root, "ca.cert.pem"))
    with open(os.path.join(root, "governance.xml"), "w", encoding="utf-8") as handle:
        handle.write(governance_xml())
    _smime_sign(root, os.path.join(root, "governance.xml"), os.path.join(root, "governance.p7s"))


def add_service(root, name, publishes, subscribes, cert_not_after, grant_not_after):
    """Issue (or re-issue: rotate) the enclave of one service."""
    _check_name(name)
    files = enclave_files()
    enclave = os.path.join(root, "enclaves", name)
    os.makedirs(enclave, exist_ok=True)
    key = os.path.join(enclave, files["private_key"])
    cert = os.path.join(enclave, files["identity_certificate"])
    # Written beside and renamed over the old ones, so a running service keeps a consistent pair.
    _new_key(key + ".new")
    _sign_identity(root, f"/O={ORGANIZATION}/CN={name}", key + ".new", cert + ".new",
                   cert_not_after)
    subject = subject_rfc2253(cert + ".new")
    not_before, not_after = _validity(grant_not_after)
    xml = os.path.join(enclave, "permissions.xml")
    with open(xml, "w", encoding="utf-8") as handle:
        handle.write(permissions_xml(name, subject, publishes, subscribes, not_before, not_after))
    _smime_sign(root, xml, os.path.join(enclave, files["permissions"]))
    os.replace(key + ".new", key)
    os.replace(cert + ".new", cert)
    with open(os.path.join(enclave, "grant.json"), "w", encoding="utf-8") as handle:
        json.dump({"name": name, "subject": subject, "publishes": publishes,
                   "subscribes": subscribes, "not_after": _iso(not_after)}, handle, indent=2)
        handle.write("\n")
    _link("../../ca.cert.pem", os.path.join(enclave, files["identity_ca"]))
    _link("../../ca.cert.pem", os.path.join(enclave, files["permissions_ca"]))
    _link("../../governance.p7s", os.path.join(enclave, files["governance"]))
    missing = [n for n in files.values() if not os.path.isfile(os.path.join(enclave, n))]
    if missing:
        raise KeystoreError(f"enclave {enclave!r}: {', '.join(missing)} not written")


def read_grant(root, name):
    """The grant.json of an enclave, or None if the service has no enclave."""
    path = os.path.join(root, "enclaves", name, "grant.json")
    try:
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as error:
        raise UsageError(f"keystore {root!r}: {path} is unreadable: {error}") from None


# ------------------------------------------------------------------ diagnosis


def _openssl_date(text):
    """openssl x509's notBefore=/notAfter= date ("Jan  1 00:00:00 2021 GMT") as UTC."""
    moment = datetime.datetime.strptime(text.strip(), "%b %d %H:%M:%S %Y %Z")
    return moment.replace(tzinfo=datetime.timezone.utc)


def _openssl_accepts(*args):
    """True if openssl succeeds with these arguments (a verification), False if it refuses."""
    return _run_openssl(*args).returncode == 0


def _signed_by(ca, p7s):
    """True if the clear-signed document p7s verifies against the CA certificate."""
    return _openssl_accepts("smime", "-verify", "-in", p7s, "-CAfile", ca, "-purpose", "any", "-out", os.devnull)


def diagnose_enclave(enclave, now=None):
    """What a vendor would refuse in an enclave directory, one sentence each (empty: nothing
    found): a missing file, an identity certificate out of its validity or not signed by the
    identity CA, a permissions grant out of its validity, a document the permissions CA did
    not sign."""
    now = now or datetime.datetime.now(datetime.timezone.utc)
    files = {role: os.path.join(enclave, name) for role, name in enclave_files().items()}
    missing = [path for path in files.values() if not os.path.isfile(path)]
    if missing:
        return [f"{path} is missing or not readable" for path in missing]
    problems = []
    cert, ca = files["identity_certificate"], files["identity_ca"]
    try:
        dates = dict(line.split("=", 1) for line in
                     _openssl("x509", "-in", cert, "-noout", "-startdate", "-enddate").splitlines() if "=" in line)
        not_before, not_after = _openssl_date(dates["notBefore"]), _openssl_date(dates["notAfter"])
    except (KeystoreError, KeyError, ValueError):
        return [f"identity certificate {cert} is not a PEM X.509 certificate"]
    if not_after < now:
        problems.append(f"identity certificate {cert} expired on {_iso(not_after)}: issue a new one with "
                        f"'tandem keystore add-service'")
    if not_before > now:
        problems.append(f"identity certificate {cert} is not valid before {_iso(not_before)}")
    if not _openssl_accepts("verify", "-no_check_time", "-CAfile", ca, cert):
        problems.append(f"identity certificate {cert} is not signed by the identity CA {os.path.basename(ca)} "
                        f"(another keystore's certificate?)")
    grant = files["permissions"]
    with open(grant, encoding="utf-8", errors="replace") as handle:
        text = handle.read()
    for tag, wrong, words in (("not_after", lambda t: t < now, "ended on"),
                              ("not_before", lambda t: t > now, "is not valid before")):
        match = re.search(rf"<{tag}>\s*([^<\s]+)\s*</{tag}>", text)
        if not match:
            continue
        try:
            moment = parse_time(match.group(1), tag)
        except UsageError:
            problems.append(f"the permissions grant in {grant} has an unreadable {tag} {match.group(1)!r}")
            continue
        if wrong(moment):
            problem = f"the permissions grant in {grant} {words} {match.group(1)} (validity {tag})"
            if tag == "not_after":
                problem += ": issue a new one with 'tandem keystore add-service'"
            problems.append(problem)
    for role in ("permissions", "governance"):
        if not _signed_by(files["permissions_ca"], files[role]):
            problems.append(f"{files[role]} is not signed by the permissions CA "
                            f"{os.path.basename(files['permissions_ca'])}")
    return problems


def enclaves_of(path):
    """The enclave directories `check` looks at: PATH itself if it is an enclave, else every
    enclave of the keystore PATH."""
    if os.path.isfile(os.path.join(path, enclave_files()["identity_certificate"])):
        return [path]
    root = os.path.join(path, "enclaves")
    if not os.path.isdir(root):
        raise UsageError(f"{path!r}: expected an enclave directory (with "
                         f"{enclave_files()['identity_certificate']}) or a keystore (with enclaves/)")
    return [os.path.join(root, n) for n in sorted(os.listdir(root)) if os.path.isdir(os.path.join(root, n))]


def check_for_run(root, grants):
    """Refuse up front a keystore that lacks a service, whose grant was made from another
    description than the compose file (least privilege would otherwise fail mid-start), or
    that a vendor would refuse (diagnose_enclave)."""
    _check_keystore(root)
    for name, grant in grants.items():
        issued = read_grant(root, name)
        if issued is None:
            raise UsageError(f"--secure {root!r}: no identity for service '{name}': run "
                             f"'tandem keystore add-service {root} {name}'")
        problems = diagnose_enclave(os.path.join(root, "enclaves", name))
        if problems:
            raise UsageError(f"--secure {root!r}: the enclave of '{name}' would be refused: "
                             f"{'; '.join(problems)}")
        for kind in ("publishes", "subscribes"):
            if sorted(issued.get(kind, [])) != sorted(getattr(grant, kind)):
                raise UsageError(
                    f"--secure {root!r}: the permissions of '{name}' grant {kind} "
                    f"{sorted(issued.get(kind, []))} but the compose file says "
                    f"{sorted(getattr(grant, kind))}: re-issue them with 'tandem keystore "
                    f"add-service {root} {name}'")


# ------------------------------------------------------------------ command line


def configure(parser):
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    check = sub.add_parser("check", help="what a vendor would refuse in an enclave or a keystore",
                           description="What a vendor would refuse in the enclave PATH, or in every "
                                       "enclave of the keystore PATH; exit 1 if anything.")
    check.add_argument("dir", metavar="PATH", help="an enclave directory or a keystore directory")
    for action, summary in (("create", "a new keystore with an enclave per compose service"),
                            ("add-service", "issue or rotate the enclave of one service")):
        p = sub.add_parser(action, help=summary, description=summary)
        p.add_argument("dir", metavar="DIR", help="keystore directory")
        if action == "add-service":
            p.add_argument("name", metavar="NAME", help="service (participant) name")
            p.add_argument("--publishes", metavar="TOPIC", action="append",
                           help="instead of the compose file: a topic it may publish "
                                "(repeatable; for participants that are not compose services)")
            p.add_argument("--subscribes", metavar="TOPIC", action="append",
                           help="instead of the compose file: a topic it may subscribe to")
            p.add_argument("--cert-not-after", metavar="TIME",
                           help="end of the identity certificate's validity (ISO date; "
                                f"default: {DEFAULT_DAYS} days from now)")
            p.add_argument("--grant-not-after", metavar="TIME",
                           help="end of the permissions grant's validity (ISO date; default: "
                                "as the certificate)")
        p.add_argument("--compose", metavar="FILE",
                       help="compose file with the x-tandem topic blocks (default: "
                            "<repo>/deploy/compose.yaml)")
        p.add_argument("--days", metavar="N", type=int, default=DEFAULT_DAYS,
                       help=f"validity of identities and grants in days (default {DEFAULT_DAYS})")


def run_check(path):
    if shutil.which("openssl") is None:
        raise KeystoreError("openssl is not installed (apt-get install openssl; "
                            "tools/install-deps.sh does it)")
    found = 0
    for enclave in enclaves_of(os.path.abspath(path)):
        problems = diagnose_enclave(enclave)
        found += len(problems)
        print(f"{enclave}: {'ok' if not problems else f'{len(problems)} problem(s)'}")
        for problem in problems:
            print(f"  {problem}")
    if found:
        raise KeystoreError(f"{found} problem(s) in {path}")
    return 0


def run(args):
    if args.action == "check":
        return run_check(args.dir)
    if args.days < 1:
        raise UsageError(f"--days {args.days}: expected a positive number of days")
    root = os.path.abspath(args.dir)
    compose = os.path.abspath(args.compose or paths.default_compose())
    default_end = datetime.datetime.now(datetime.timezone.utc) + datetime.timedelta(days=args.days)
    if shutil.which("openssl") is None:
        raise KeystoreError("openssl is not installed (apt-get install openssl; "
                            "tools/install-deps.sh does it)")
    if args.action == "create":
        grants = load_topic_grants(compose)
        create(root, args.days)
        for name, grant in grants.items():
            add_service(root, name, grant.publishes, grant.subscribes, default_end, default_end)
        print(f"tandem keystore: created {root} with {len(grants)} enclaves "
              f"({', '.join(grants)}) from {compose}")
        return 0
    _check_keystore(root)
    if args.publishes is not None or args.subscribes is not None:
        publishes, subscribes = args.publishes or [], args.subscribes or []
        _check_topics(publishes, "--publishes")
        _check_topics(subscribes, "--subscribes")
    else:
        grants = load_topic_grants(compose)
        if args.name not in grants:
            raise UsageError(f"service {args.name!r} is not in {compose}: expected one of "
                             f"{', '.join(grants)} (or give --publishes/--subscribes)")
        publishes, subscribes = grants[args.name].publishes, grants[args.name].subscribes
    cert_end = parse_time(args.cert_not_after, "--cert-not-after") if args.cert_not_after else default_end
    grant_end = (parse_time(args.grant_not_after, "--grant-not-after") if args.grant_not_after
                 else cert_end)
    add_service(root, args.name, publishes, subscribes, cert_end, grant_end)
    print(f"tandem keystore: issued {args.name} (publishes {len(publishes)}, subscribes "
          f"{len(subscribes)} topics) in {root}")
    return 0


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
