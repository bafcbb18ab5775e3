"""Tests of `tandem keystore` (tools/tandem_cli/keystore.py) and of the runner's checks of
--secure, with openssl itself as the judge of what was made: the chain verifies, the
documents are signed by the CA, each grant lists exactly the topics of the service's
x-tandem block in the compose file, and a keystore that does not match the compose file, or
a mixed-vendor secure run, is refused before anything starts."""

import json
import os
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

import yaml

SOURCE_DIR = os.environ.get("TANDEM_SOURCE_DIR") or os.path.abspath(
    os.path.join(os.path.dirname(__file__), "..", ".."))
TOOLS_DIR = os.path.join(SOURCE_DIR, "tools")
ENTRY = os.path.join(TOOLS_DIR, "tandem")
COMPOSE = os.path.join(SOURCE_DIR, "deploy", "compose.yaml")
sys.path.insert(0, TOOLS_DIR)

from tandem_cli import compose  # noqa: E402
from tandem_cli.errors import UsageError  # noqa: E402


def tandem(*args, env=None):
    return subprocess.run([sys.executable, ENTRY, *args], capture_output=True, text=True,
                          timeout=120, env={**os.environ, **(env or {})})


def openssl(*args):
    return subprocess.run(["openssl", *args], capture_output=True, text=True, timeout=60)


def topics_of(permissions_xml, kind):
    """The topics under <publish> or <subscribe> of a permissions document."""
    root = ET.parse(permissions_xml).getroot()
    return sorted(t.text for element in root.iter(kind) for t in element.iter("topic"))


class Keystore(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="tandem-keystore-test-")
        cls.ks = os.path.join(cls.tmp.name, "ks")
        res = tandem("keystore", "create", cls.ks)
        assert res.returncode == 0, res.stderr
        cls.grants = compose.load_topic_grants(COMPOSE)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def enclave(self, name, file=""):
        return os.path.join(self.ks, "enclaves", name, file)

    def test_one_enclave_per_compose_service(self):
        with open(COMPOSE, encoding="utf-8") as handle:
            services = list(yaml.safe_load(handle)["services"])
        made = set(os.listdir(os.path.join(self.ks, "enclaves"))) - {"rotated"}  # another test's
        self.assertEqual(sorted(made), sorted(services))

    def test_grants_are_exactly_the_compose_topics(self):
        for name, grant in self.grants.items():
            xml = self.enclave(name, "permissions.xml")
            self.assertEqual(topics_of(xml, "publish"), grant.publishes, name)
            self.assertEqual(topics_of(xml, "subscribe"), grant.subscribes, name)
            root = ET.parse(xml).getroot()
            self.assertEqual([d.text for d in root.iter("default")], ["DENY"], name)
            # Every service publishes its heartbeat and status (runtime/service.cpp).
            self.assertIn("tandem/heartbeat", grant.publishes)
            self.assertIn("tandem/status", grant.publishes)
        # Least privilege: the agents may not publish human forces, the bridge no rotor commands.
        self.assertNotIn("tandem/human_wrench", self.grants["agent-1"].publishes)
        self.assertNotIn("tandem/rotor_cmd", self.grants["force-bridge"].publishes)
        self.assertEqual(self.grants["agent-2"].publishes,
                         ["tandem/heartbeat", "tandem/rotor_cmd", "tandem/status"])
        # Each agent reads only its own UAV's slice of the allocation; the allocator writes them all.
        for uav, other in ((1, 2), (2, 1)):
            subscribes = self.grants[f"agent-{uav}"].subscribes
            self.assertIn(f"tandem/allocation/uav{uav}", subscribes)
            self.assertNotIn(f"tandem/allocation/uav{other}", subscribes)
            self.assertNotIn("tandem/allocation", subscribes)
        self.assertTrue({"tandem/allocation/uav1", "tandem/allocation/uav2"} <= set(self.grants["allocator"].publishes))

    def test_identities_chain_to_the_ca_and_subjects_match(self):
        ca = os.path.join(self.ks, "ca.cert.pem")
        for name in self.grants:
            cert = self.enclave(name, "cert.pem")
            res = openssl("verify", "-CAfile", ca, cert)
            self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
            text = openssl("x509", "-in", cert, "-noout", "-text").stdout
            self.assertIn("ecdsa-with-SHA256", text)
            self.assertIn("prime256v1", text)
            subject = openssl("x509", "-in", cert, "-noout", "-subject", "-nameopt",
                              "RFC2253").stdout.strip().removeprefix("subject=")
            self.assertEqual(subject, f"CN={name},O=Tandem")
            root = ET.parse(self.enclave(name, "permissions.xml")).getroot()
            self.assertEqual([s.text for s in root.iter("subject_name")], [subject])
            self.assertEqual(os.stat(self.enclave(name, "key.pem")).st_mode & 0o077, 0)

    def test_documents_are_signed_by_the_ca(self):
        ca = os.path.join(self.ks, "ca.cert.pem")
        for p7s in [os.path.join(self.ks, "governance.p7s"),
                    *(self.enclave(n, "permissions.p7s") for n in self.grants)]:
            res = openssl("smime", "-verify", "-in", p7s, "-CAfile", ca, "-out", os.devnull)
            self.assertEqual(res.returncode, 0, f"{p7s}: {res.stderr}")
        other = os.path.join(self.tmp.name, "other.pem")
        openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256",
                "-nodes", "-keyout", os.path.join(self.tmp.name, "other.key"), "-subj",
                "/CN=other", "-out", other)
        res = openssl("smime", "-verify", "-in", os.path.join(self.ks, "governance.p7s"),
                      "-CAfile", other, "-out", os.devnull)
        self.assertNotEqual(res.returncode, 0, "governance verified against an unrelated CA")

    def test_governance_encrypts_and_admits_no_unauthenticated_participant(self):
        root = ET.parse(os.path.join(self.ks, "governance.xml")).getroot()
        rule = root.find("./domain_access_rules/domain_rule")
        self.assertEqual(rule.findtext("allow_unauthenticated_participants"), "false")
        self.assertEqual(rule.findtext("enable_join_access_control"), "true")
        self.assertEqual(rule.findtext("discovery_protection_kind"), "ENCRYPT")
        self.assertEqual(rule.findtext("liveliness_protection_kind"), "ENCRYPT")
        topic = rule.find("./topic_access_rules/topic_rule")
        self.assertEqual(topic.findtext("data_protection_kind"), "ENCRYPT")
        self.assertEqual(topic.findtext("enable_write_access_control"), "true")
        self.assertEqual(topic.findtext("enable_read_access_control"), "true")

    def test_add_service_rotates_and_can_issue_expired_validity(self):
        name = "rotated"
        res = tandem("keystore", "add-service", self.ks, name, "--publishes", "tandem/heartbeat")
        self.assertEqual(res.returncode, 0, res.stderr)
        first = open(self.enclave(name, "cert.pem")).read()
        first_key = open(self.enclave(name, "key.pem")).read()
        res = tandem("keystore", "add-service", self.ks, name, "--publishes", "tandem/heartbeat",
                     "--cert-not-after", "2021-01-01", "--grant-not-after", "2021-06-01T00:00:00Z")
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertNotEqual(open(self.enclave(name, "cert.pem")).read(), first)
        self.assertNotEqual(open(self.enclave(name, "key.pem")).read(), first_key)
        end = openssl("x509", "-in", self.enclave(name, "cert.pem"), "-noout", "-enddate").stdout
        self.assertIn("2021", end)
        root = ET.parse(self.enclave(name, "permissions.xml")).getroot()
        self.assertEqual(root.findtext(".//not_after"), "2021-06-01T00:00:00Z")
        with open(self.enclave(name, "grant.json"), encoding="utf-8") as handle:
            grant = json.load(handle)
        self.assertEqual(grant["publishes"], ["tandem/heartbeat"])
        self.assertEqual(grant["subscribes"], [])

    def test_bad_input_is_named(self):
        res = tandem("keystore", "add-service", self.ks, "no-such-service")
        self.assertEqual(res.returncode, 2)
        self.assertIn("'no-such-service' is not in", res.stderr)
        res = tandem("keystore", "add-service", self.ks, "x", "--publishes", "bad topic!")
        self.assertEqual(res.returncode, 2)
        self.assertIn("'bad topic!'", res.stderr)
        res = tandem("keystore", "create", self.ks)
        self.assertEqual(res.returncode, 2)
        self.assertIn("not empty", res.stderr)
        res = tandem("keystore", "add-service", os.path.join(self.tmp.name, "nothing"), "plant")
        self.assertEqual(res.returncode, 2)
        self.assertIn("tandem keystore create", res.stderr)

    def test_a_service_without_topics_is_refused(self):
        with open(COMPOSE, encoding="utf-8") as handle:
            document = yaml.safe_load(handle)
        del document["services"]["allocator"]["x-tandem"]["publishes"]
        del document["services"]["allocator"]["x-tandem"]["subscribes"]
        path = os.path.join(self.tmp.name, "no-topics.yaml")
        with open(path, "w", encoding="utf-8") as handle:
            yaml.safe_dump(document, handle)
        with self.assertRaises(UsageError) as caught:
            compose.load_topic_grants(path)
        self.assertIn("service 'allocator'", str(caught.exception))
        self.assertIn("publishes", str(caught.exception))

    def test_run_refuses_a_keystore_made_from_another_description(self):
        with open(COMPOSE, encoding="utf-8") as handle:
            document = yaml.safe_load(handle)
        document["services"]["allocator"]["x-tandem"]["publishes"].append("tandem/extra")
        path = os.path.join(self.tmp.name, "changed.yaml")
        with open(path, "w", encoding="utf-8") as handle:
            yaml.safe_dump(document, handle)
        scenario = os.path.join(SOURCE_DIR, "scenarios", "hover.yaml")
        res = tandem("run", "--compose", path, "--scenario", scenario, "--out",
                     os.path.join(self.tmp.name, "out"), "--secure", self.ks, "--dds", "cyclonedds")
        self.assertEqual(res.returncode, 2, res.stdout + res.stderr)
        self.assertIn("permissions of 'allocator'", res.stderr)
        self.assertIn("add-service", res.stderr)

    def test_secure_mixed_vendors_are_refused_up_front(self):
        scenario = os.path.join(SOURCE_DIR, "scenarios", "hover.yaml")
        for base, other in (("fastdds", "cyclonedds"), ("cyclonedds", "fastdds")):
            out = os.path.join(self.tmp.name, f"mixed-{base}")
            res = tandem("run", "--scenario", scenario, "--out", out, "--secure", self.ks,
                         "--dds", base, "--dds-of", f"plant={other}")
            self.assertEqual(res.returncode, 2, res.stdout + res.stderr)
            self.assertIn("mixed DDS vendors is refused", res.stderr)
            self.assertIn("Fast DDS 2.9", res.stderr)
            self.assertFalse(os.path.exists(os.path.join(out, "logs")), "something was started")


class KeystoreCheck(unittest.TestCase):
    """`tandem keystore check`: what a vendor would refuse, said before a participant exists
    (the services only name the command; `tandem run --secure` runs it up front)."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="tandem-keystore-check-")
        cls.ks = os.path.join(cls.tmp.name, "ks")
        cls.rogue = os.path.join(cls.tmp.name, "rogue")
        for root in (cls.ks, cls.rogue):
            res = tandem("keystore", "create", root)
            assert res.returncode == 0, res.stderr

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def issue(self, name, *args):
        res = tandem("keystore", "add-service", self.ks, name, "--publishes", "tandem/heartbeat", *args)
        self.assertEqual(res.returncode, 0, res.stderr)
        return os.path.join(self.ks, "enclaves", name)

    def test_a_fresh_keystore_is_ok(self):
        res = tandem("keystore", "check", self.ks)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        self.assertIn(os.path.join(self.ks, "enclaves", "plant") + ": ok", res.stdout)

    def test_expired_certificate_and_grant_are_named_with_their_dates(self):
        enclave = self.issue("old", "--cert-not-after", "2021-01-01", "--grant-not-after", "2021-06-01")
        res = tandem("keystore", "check", enclave)
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn(f"identity certificate {enclave}/cert.pem expired on 2021-01-01", res.stdout)
        self.assertIn(f"the permissions grant in {enclave}/permissions.p7s ended on 2021-06-01", res.stdout)
        self.assertIn("2 problem(s)", res.stderr)

    def test_a_grant_not_yet_valid_is_named(self):
        enclave = self.issue("later")
        with open(os.path.join(enclave, "permissions.xml"), encoding="utf-8") as handle:
            text = handle.read()
        start = ET.fromstring(text).findtext(".//not_before")
        text = text.replace(f"<not_before>{start}</not_before>", "<not_before>2999-01-01T00:00:00Z</not_before>")
        path = os.path.join(enclave, "permissions.xml")
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text)
        signed = openssl("smime", "-sign", "-in", path, "-text", "-out", os.path.join(enclave, "permissions.p7s"),
                         "-signer", os.path.join(self.ks, "ca.cert.pem"),
                         "-inkey", os.path.join(self.ks, "private", "ca.key.pem"))
        self.assertEqual(signed.returncode, 0, signed.stderr)
        res = tandem("keystore", "check", enclave)
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn("is not valid before 2999-01-01T00:00:00Z (validity not_before)", res.stdout)

    def test_another_keystores_identity_and_grant_are_named(self):
        enclave = self.issue("swapped")
        for name in ("cert.pem", "permissions.p7s"):
            with open(os.path.join(self.rogue, "enclaves", "plant", name), "rb") as src:
                data = src.read()
            with open(os.path.join(enclave, name), "wb") as dst:
                dst.write(data)
        res = tandem("keystore", "check", enclave)
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn("cert.pem is not signed by the identity CA identity_ca.cert.pem", res.stdout)
        self.assertIn("permissions.p7s is not signed by the permissions CA permissions_ca.cert.pem", res.stdout)

    def test_every_file_of_the_layout_is_written_and_a_missing_one_is_named(self):
        from tandem_cli import keystore
        layout = keystore.enclave_files()
        # common/bus/enclave_files.txt: the six files of the builtin plugins.
        self.assertEqual(sorted(layout), sorted(["identity_ca", "identity_certificate", "private_key",
                                                 "permissions_ca", "governance", "permissions"]))
        enclave = self.issue("partial")
        for name in layout.values():
            self.assertTrue(os.path.isfile(os.path.join(enclave, name)), name)
        os.remove(os.path.join(enclave, layout["private_key"]))
        res = tandem("keystore", "check", enclave)
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn(f"{enclave}/key.pem is missing or not readable", res.stdout)

    def test_a_path_that_is_neither_is_a_usage_error(self):
        res = tandem("keystore", "check", self.tmp.name)
        self.assertEqual(res.returncode, 2, res.stdout + res.stderr)
        self.assertIn("expected an enclave directory", res.stderr)

    def test_run_refuses_an_expired_enclave_before_starting_anything(self):
        ks = os.path.join(self.tmp.name, "expired-plant")
        res = tandem("keystore", "create", ks)
        self.assertEqual(res.returncode, 0, res.stderr)
        res = tandem("keystore", "add-service", ks, "plant", "--cert-not-after", "2021-01-01")
        self.assertEqual(res.returncode, 0, res.stderr)
        out = os.path.join(self.tmp.name, "expired-out")
        scenario = os.path.join(SOURCE_DIR, "scenarios", "hover.yaml")
        res = tandem("run", "--scenario", scenario, "--out", out, "--secure", ks, "--dds", "cyclonedds")
        self.assertEqual(res.returncode, 2, res.stdout + res.stderr)
        self.assertIn("the enclave of 'plant' would be refused", res.stderr)
        self.assertIn("expired on 2021-01-01", res.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "logs")), "something was started")


if __name__ == "__main__":
    unittest.main(verbosity=2)
