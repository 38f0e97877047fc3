"""A networked run over Zenoh's mutual TLS, with certificates made here (loopback only).

The certificates come from the ``openssl`` command (the test is skipped without it): a CA and
one node certificate for 127.0.0.1 that every process uses both to listen and to connect. The
run passes the Zenoh configuration file through (``--zenoh-config``) to the world and its
agents; it must give the in-process trajectory, and a peer without a client certificate must
not get in.
"""

import json
import shutil
import subprocess
import time

import pytest

zenoh = pytest.importorskip("zenoh", reason="the networked transport needs eclipse-zenoh")

from swarmpc.config.catalog import resolve_scenario_path  # noqa: E402
from swarmpc.config.load import load_scenario  # noqa: E402
from swarmpc.sim.loop import simulate  # noqa: E402
from swarmpc.sim.world import free_port, run_networked  # noqa: E402
from swarmpc.sim.zenoh_transport import Bus, zenoh_config  # noqa: E402

OPENSSL = shutil.which("openssl")
pytestmark = pytest.mark.skipif(OPENSSL is None, reason="making test certificates needs openssl")

EXT = """subjectAltName=IP:127.0.0.1,DNS:localhost
basicConstraints=CA:FALSE
keyUsage=digitalSignature,keyEncipherment
extendedKeyUsage=serverAuth,clientAuth
"""


def _openssl(*args, cwd):
    subprocess.run([OPENSSL, *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def _config(path, **tls):
    """A Zenoh configuration file (JSON5) holding only ``transport/link/tls``."""
    fields = ",\n".join(f"    {k}: {json.dumps(v if isinstance(v, bool) else str(v))}"
                         for k, v in tls.items())  # fmt: skip
    path.write_text("{ transport: { link: { tls: {\n" + fields + "\n} } } }\n")
    return path


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    d = tmp_path_factory.mktemp("tls")
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out",
             "ca.pem", "-days", "1", "-subj", "/CN=swarmpc test CA", cwd=d)  # fmt: skip
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "node.key", "-out", "node.csr",
             "-subj", "/CN=localhost", cwd=d)  # fmt: skip
    (d / "ext.cnf").write_text(EXT)
    _openssl("x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
             "-CAcreateserial", "-out", "node.pem", "-days", "1", "-extfile", "ext.cnf",
             cwd=d)  # fmt: skip
    mutual = _config(
        d / "mtls.json5",
        root_ca_certificate=d / "ca.pem",
        listen_private_key=d / "node.key",
        listen_certificate=d / "node.pem",
        enable_mtls=True,
        connect_private_key=d / "node.key",
        connect_certificate=d / "node.pem",
        verify_name_on_connect=True,
    )
    no_client_cert = _config(d / "ca-only.json5", root_ca_certificate=d / "ca.pem")
    return mutual, no_client_cert


def test_networked_run_over_mutual_tls_is_identical_to_the_in_process_run(certs):
    mutual, _ = certs
    path = resolve_scenario_path("example1-circle-cgwo-v1")
    scenario = load_scenario(path, ["simulation.steps=8"])
    local = simulate(scenario)
    endpoint = f"tls/127.0.0.1:{free_port()}"
    net = run_networked(scenario, listen=endpoint, zenoh_config=mutual)
    assert (net.states == local.states).all() and (net.controls == local.controls).all()
    assert net.network["total"]["late_controls"] == 0


def test_a_peer_without_a_client_certificate_does_not_get_in(certs):
    mutual, ca_only = certs
    endpoint = f"tls/127.0.0.1:{free_port()}"
    server = Bus(listen=[endpoint], config=mutual)
    try:
        outsiders = [
            zenoh.open(zenoh_config(["tcp/127.0.0.1:0"], [endpoint])),
            zenoh.open(zenoh_config(["tcp/127.0.0.1:0"], [endpoint], ca_only)),
        ]
        insider = Bus(listen=["tls/127.0.0.1:0"], connect=[endpoint], config=mutual)
        try:
            end = time.monotonic() + 10
            while not list(insider.session.info.peers_zid()) and time.monotonic() < end:
                time.sleep(0.05)
            assert list(insider.session.info.peers_zid())  # the certified peer got in ...
            time.sleep(1.0)
            for session in outsiders:  # ... in the same time, the others did not
                assert list(session.info.peers_zid()) == []
        finally:
            insider.close()
            for session in outsiders:
                session.close()
    finally:
        server.close()
