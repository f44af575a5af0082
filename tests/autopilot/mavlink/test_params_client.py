"""The ground station's parameter client against the real parameter server, with loss."""

from __future__ import annotations

import math

import pytest

from autopilot.mavlink.params_client import FetchDone, ParamClient, SetOutcome, SetResult
from autopilot.mavlink.params_server import ParamServer
from autopilot.vocabulary.params import PARAMS, defaults


class Silent:
    """A vehicle that never answers."""

    def handle(self, msg, now):
        return []

    def poll(self, now):
        return []


def fetch(link, client):
    link.exchange(client.fetch_all(link.now))
    link.run(lambda: not client.fetching)
    return [e for e in client.take_events() if isinstance(e, FetchDone)]


def test_fetch_all_on_a_clean_link(duplex):
    client = ParamClient()
    link = duplex(ParamServer(), client)
    [done] = fetch(link, client)
    assert done.complete and done.total == len(PARAMS) and done.missing == ()
    assert client.values == pytest.approx(defaults())
    assert client.progress == (len(PARAMS), len(PARAMS))


@pytest.mark.parametrize("seed", range(5))
def test_fetch_all_with_30_percent_loss_both_ways_completes(duplex, seed):
    server = ParamServer({"PID_KP": 3.25})
    client = ParamClient()
    link = duplex(server, client, loss=0.3, seed=seed)
    [done] = fetch(link, client)
    assert done.complete, done
    assert link.dropped > 0
    assert client.values["PID_KP"] == 3.25
    assert set(client.values) == set(PARAMS)


def test_fetch_from_a_silent_vehicle_gives_up_after_the_retries(duplex):
    client = ParamClient(retry_interval=0.5, timeout=2.0)
    link = duplex(Silent(), client)
    [done] = fetch(link, client)
    assert not done.complete and done.received == 0
    requests = [m for m in link.vehicle.received if m.get_type() == "PARAM_REQUEST_LIST"]
    assert len(requests) == 1 + 3  # at 0, 0.5, 1.0, 1.5 s
    assert link.now == pytest.approx(2.0, abs=0.02)


def set_and_wait(link, client, name, value):
    link.exchange(client.set(name, value, link.now))
    link.run(lambda: not client.pending_sets)
    [result] = [e for e in client.take_events() if isinstance(e, SetResult)]
    return result


def test_set_accepted(duplex):
    server = ParamServer()
    client = ParamClient()
    link = duplex(server, client)
    result = set_and_wait(link, client, "PID_KD", 12.3)
    assert result.outcome is SetOutcome.ACCEPTED and result.value == 12.3
    assert server.values["PID_KD"] == 12.3 and client.values["PID_KD"] == 12.3
    assert "PID_KD set to 12.3" in result.describe()


@pytest.mark.parametrize(("value", "reason_part"), [
    (math.nan, "NaN"), (math.inf, "infinite"), (-5.0, "out of range"),
])
def test_set_refused_reports_the_kept_value_and_the_reason(duplex, value, reason_part):
    server = ParamServer({"PID_KP": 7.0})
    client = ParamClient()
    link = duplex(server, client)
    result = set_and_wait(link, client, "PID_KP", value)
    assert result.outcome is SetOutcome.REFUSED
    assert result.value == 7.0 and reason_part in result.reason
    assert server.values["PID_KP"] == 7.0


def test_a_long_refusal_reason_arrives_whole(duplex):
    client = ParamClient()
    link = duplex(ParamServer(), client)
    result = set_and_wait(link, client, "L1_THETA_MAX", 123456.0)
    # "L1_THETA_MAX refused: 123456 out of range [0, 10000] N" is longer than one STATUSTEXT
    assert result.outcome is SetOutcome.REFUSED
    assert result.reason == "123456 out of range [0, 10000] N"


def test_set_of_an_unknown_name_is_refused_at_once(duplex):
    client = ParamClient()
    link = duplex(ParamServer(), client)
    result = set_and_wait(link, client, "NO_SUCH", 1.0)
    assert result.outcome is SetOutcome.REFUSED and result.reason == "unknown parameter"
    assert link.now == 0.0


def test_set_times_out_without_an_echo(duplex):
    client = ParamClient(retry_interval=0.5, timeout=1.5)
    link = duplex(Silent(), client)
    result = set_and_wait(link, client, "PID_KP", 9.0)
    assert result.outcome is SetOutcome.TIMEOUT and result.value is None
    assert len([m for m in link.vehicle.received if m.get_type() == "PARAM_SET"]) == 3


@pytest.mark.parametrize("seed", range(5))
def test_set_with_loss_ends_accepted(duplex, seed):
    server = ParamServer()
    client = ParamClient()
    link = duplex(server, client, loss=0.3, seed=seed)
    result = set_and_wait(link, client, "OBS_ALPHA", 0.35)
    assert result.outcome is SetOutcome.ACCEPTED and server.values["OBS_ALPHA"] == 0.35


def test_a_stale_list_copy_during_a_fetch_is_not_a_refusal(carry):
    server = ParamServer(per_poll=100)
    client = ParamClient()
    # The vehicle lists the old PID_KP before it sees our PARAM_SET; the copy overtakes the echo.
    listing = carry(client.fetch_all(0.0))
    old_list = server.handle(listing[0], 0.0)
    [param_set] = carry(client.set("PID_KP", 5.5, 0.0))
    echo = server.handle(param_set, 0.0)
    for m in carry(old_list + echo, 1, 1):
        client.handle(m, 0.01)
    [result] = [e for e in client.take_events() if isinstance(e, SetResult)]
    assert result.outcome is SetOutcome.ACCEPTED and client.values["PID_KP"] == 5.5


def test_int_parameter_is_sent_with_its_own_type(duplex):
    server = ParamServer()
    client = ParamClient()
    link = duplex(server, client)
    result = set_and_wait(link, client, "LOOP_RATE_HZ", 200)
    assert result.outcome is SetOutcome.ACCEPTED
    [sent] = [m for m in link.vehicle.received if m.get_type() == "PARAM_SET"]
    assert sent.param_type == int(PARAMS["LOOP_RATE_HZ"].ptype) and sent.param_value == 200.0
