"""The ROBOTIS SDK (dynamixel-sdk, unmodified) as the client of `stride mock-servos` over
a pseudo-terminal: every instruction family, access rules and error codes."""

from __future__ import annotations

import math
import time

import pytest
from dynamixel_sdk import port_handler
from dynamixel_sdk import (COMM_RX_TIMEOUT, COMM_SUCCESS, GroupBulkRead, GroupBulkWrite, GroupSyncRead,
                           GroupSyncWrite, PacketHandler, PortHandler)

from stride.dxl import protocol as P
from stride.dxl.testing import MockServos

pytestmark = pytest.mark.timeout(120)

ROBOT_YAML = """\
name: three
servos:
  a: {id: 1, model: xm430-w350, offset: 0.0, direction: 1}
  b: {id: 2, model: xl430-w250, offset: 0.0, direction: 1}
  c: {id: 3, model: xm540-w270, offset: 0.0, direction: -1}
"""


@pytest.fixture(scope="module")
def mock(tmp_path_factory):
    d = tmp_path_factory.mktemp("robot")
    (d / "robot.yaml").write_text(ROBOT_YAML)
    with MockServos("--model", str(d), "--seed", "1") as m:
        yield m


@pytest.fixture(scope="module")
def sdk(mock):
    # The SDK waits 2 x LATENCY_TIMER + 2 ms for a reply (the USB adapter's latency, 16 ms).
    # The mock answers through a pseudo-terminal from another process, which a busy 2-core
    # machine can hold off for longer than 34 ms: give it the latency of a slow adapter.
    saved = port_handler.LATENCY_TIMER
    port_handler.LATENCY_TIMER = 100
    port = PortHandler(mock.path)
    assert port.openPort()
    assert port.setBaudRate(2_000_000)
    yield port, PacketHandler(2.0)
    port.closePort()
    port_handler.LATENCY_TIMER = saved


@pytest.fixture(autouse=True)
def fresh(mock, sdk):
    """Each test starts from factory-default servos (ID and baud kept), torque off."""
    port, ph = sdk
    mock.control("fault clear")
    for i in (1, 2, 3):
        ph.reboot(port, i)
        ph.factoryReset(port, i, 0x02)
    yield


def ok(result):
    *values, comm, err = result if len(result) == 3 else (None, *result)
    assert comm == COMM_SUCCESS, f"communication failed: {comm}"
    assert err == 0, f"servo error {err:#x}"
    return values[0] if values else None


def test_ping_models(sdk):
    port, ph = sdk
    assert [ok(ph.ping(port, i)) for i in (1, 2, 3)] == [1020, 1060, 1120]


def test_ping_missing_id_times_out(sdk):
    port, ph = sdk
    _, comm, _ = ph.ping(port, 9)
    assert comm == COMM_RX_TIMEOUT


def test_broadcast_ping(sdk):
    port, ph = sdk
    found, comm = ph.broadcastPing(port)
    assert comm == COMM_SUCCESS
    assert {i: v[0] for i, v in found.items()} == {1: 1020, 2: 1060, 3: 1120}


def test_read_write_every_size(sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 1, 65, 1))                    # LED
    assert ok(ph.read1ByteTxRx(port, 1, 65)) == 1
    ok(ph.write2ByteTxRx(port, 1, 84, 640))                  # Position P Gain
    assert ok(ph.read2ByteTxRx(port, 1, 84)) == 640
    ok(ph.write4ByteTxRx(port, 1, 112, 123))                 # Profile Velocity
    assert ok(ph.read4ByteTxRx(port, 1, 112)) == 123
    data = ok(ph.readTxRx(port, 1, 0, 3))                    # model number + model info byte
    assert data[0] | data[1] << 8 == 1020


def test_defaults_per_model(sdk):
    port, ph = sdk
    assert ok(ph.read1ByteTxRx(port, 1, 9)) == 250           # Return Delay Time
    assert ok(ph.read2ByteTxRx(port, 1, 38)) == 1193         # XM430 Current Limit
    assert ok(ph.read2ByteTxRx(port, 3, 38)) == 2047         # XM540 Current Limit
    assert ok(ph.read4ByteTxRx(port, 2, 44)) == 265          # XL430 Velocity Limit
    assert ok(ph.read1ByteTxRx(port, 1, 68)) == 2            # Status Return Level
    assert ok(ph.read1ByteTxRx(port, 1, 63)) == 0x34         # Shutdown


def test_read_only_write_is_access_error(sdk):
    port, ph = sdk
    comm, err = ph.write2ByteTxRx(port, 1, 0, 1234)          # Model Number
    assert comm == COMM_SUCCESS and err == P.Err.ACCESS
    comm, err = ph.write4ByteTxRx(port, 1, 132, 0)           # Present Position
    assert comm == COMM_SUCCESS and err == P.Err.ACCESS
    comm, err = ph.write2ByteTxRx(port, 2, 38, 100)          # XL430 has no Current Limit
    assert comm == COMM_SUCCESS and err == P.Err.ACCESS


def test_eeprom_locked_while_torque_on(sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 1, 64, 1))
    comm, err = ph.write1ByteTxRx(port, 1, 11, 1)            # Operating Mode
    assert comm == COMM_SUCCESS and err == P.Err.ACCESS
    assert ok(ph.read1ByteTxRx(port, 1, 11)) == 3
    ok(ph.write1ByteTxRx(port, 1, 64, 0))
    ok(ph.write1ByteTxRx(port, 1, 11, 1))
    assert ok(ph.read1ByteTxRx(port, 1, 11)) == 1


def test_range_length_and_limit_errors(sdk):
    port, ph = sdk
    assert ph.write1ByteTxRx(port, 1, 11, 2)[1] == P.Err.DATA_RANGE      # no operating mode 2
    assert ph.write1ByteTxRx(port, 2, 11, 0)[1] == P.Err.DATA_RANGE      # XL430 has no current mode
    assert ph.write2ByteTxRx(port, 1, 116, 10)[1] == P.Err.DATA_LENGTH   # half of Goal Position
    ok(ph.write4ByteTxRx(port, 1, 48, 3000))                             # Max Position Limit
    assert ph.write4ByteTxRx(port, 1, 116, 3500)[1] == P.Err.DATA_LIMIT


def wait_position(port, ph, dxl_id, goal, tol=3, tries=400):
    for _ in range(tries):
        pos = ok(ph.read4ByteTxRx(port, dxl_id, 132))
        if abs(pos - goal) <= tol:
            return pos
        time.sleep(0.005)
    return pos


def test_sync_write_then_sync_and_fast_sync_read(sdk):
    port, ph = sdk
    goals = {1: 2500, 2: 1800, 3: 2100}
    tw = GroupSyncWrite(port, ph, 64, 1)
    for i in goals:
        tw.addParam(i, [1])
    assert tw.txPacket() == COMM_SUCCESS
    gw = GroupSyncWrite(port, ph, 116, 4)
    for i, g in goals.items():
        gw.addParam(i, list(P.le(g, 4)))
    assert gw.txPacket() == COMM_SUCCESS
    for i, g in goals.items():
        assert abs(wait_position(port, ph, i, g) - g) <= 3
    gr = GroupSyncRead(port, ph, 126, 10)
    for i in goals:
        gr.addParam(i)
    assert gr.txRxPacket() == COMM_SUCCESS
    slow = {i: gr.getData(i, 132, 4) for i in goals}
    assert gr.fastSyncRead() == COMM_SUCCESS
    fast = {i: gr.getData(i, 132, 4) for i in goals}
    for i, g in goals.items():
        assert abs(slow[i] - g) <= 3 and abs(fast[i] - g) <= 3


def test_bulk_write_bulk_read_and_fast_bulk_read(sdk):
    port, ph = sdk
    bw = GroupBulkWrite(port, ph)
    bw.addParam(1, 65, 1, [1])                               # LED
    bw.addParam(2, 84, 2, list(P.le(700, 2)))                # Position P Gain
    bw.addParam(3, 112, 4, list(P.le(55, 4)))                # Profile Velocity
    assert bw.txPacket() == COMM_SUCCESS
    br = GroupBulkRead(port, ph)
    br.addParam(1, 65, 1)
    br.addParam(2, 84, 2)
    br.addParam(3, 112, 4)
    assert br.txRxPacket() == COMM_SUCCESS
    assert (br.getData(1, 65, 1), br.getData(2, 84, 2), br.getData(3, 112, 4)) == (1, 700, 55)
    assert br.fastBulkRead() == COMM_SUCCESS
    assert (br.getData(1, 65, 1), br.getData(2, 84, 2), br.getData(3, 112, 4)) == (1, 700, 55)


def test_reg_write_and_action(sdk):
    port, ph = sdk
    ok(ph.regWriteTxRx(port, 1, 65, 1, [1]))
    assert ok(ph.read1ByteTxRx(port, 1, 69)) == 1            # Registered Instruction
    assert ok(ph.read1ByteTxRx(port, 1, 65)) == 0
    ph.action(port, P.BROADCAST_ID)
    assert ok(ph.read1ByteTxRx(port, 1, 65)) == 1
    assert ok(ph.read1ByteTxRx(port, 1, 69)) == 0


def test_hardware_error_alert_torque_off_and_reboot(mock, sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 3, 64, 1))
    mock.control("fault hwerror 3 overload")
    model, comm, err = ph.ping(port, 3)
    assert comm == COMM_SUCCESS and err & P.ALERT
    status, comm, err = ph.read1ByteTxRx(port, 3, 70)
    assert status == 0x20 and err & P.ALERT
    assert ph.read1ByteTxRx(port, 3, 64)[0] == 0             # torque went off (Shutdown covers overload)
    assert ph.write1ByteTxRx(port, 3, 64, 1)[1] & 0x7F == P.Err.RESULT_FAIL
    comm, err = ph.reboot(port, 3)                           # answered before it reboots: still alerting
    assert comm == COMM_SUCCESS and err == P.ALERT
    assert ok(ph.read1ByteTxRx(port, 3, 70)) == 0
    ok(ph.write1ByteTxRx(port, 3, 64, 1))


def test_reboot_resets_ram_keeps_eeprom(sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 1, 9, 0))                     # EEPROM: Return Delay Time
    ok(ph.write1ByteTxRx(port, 1, 65, 1))                    # RAM: LED
    ok(ph.reboot(port, 1))
    assert ok(ph.read1ByteTxRx(port, 1, 9)) == 0
    assert ok(ph.read1ByteTxRx(port, 1, 65)) == 0
    ok(ph.write1ByteTxRx(port, 1, 9, 250))


def test_factory_reset_keeps_id_and_baud(sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 2, 9, 10))
    ok(ph.write1ByteTxRx(port, 2, 8, 4))                     # 2 Mbps
    ok(ph.factoryReset(port, 2, 0x02))
    assert ok(ph.read1ByteTxRx(port, 2, 9)) == 250
    assert ok(ph.read1ByteTxRx(port, 2, 8)) == 4
    ok(ph.factoryReset(port, 2, 0x01))
    assert ok(ph.read1ByteTxRx(port, 2, 8)) == 1


def test_status_return_level_one_silences_writes(sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 1, 68, 1))
    comm, _ = ph.write1ByteTxRx(port, 1, 65, 1)
    assert comm == COMM_RX_TIMEOUT                           # the write happened, no status came
    assert ok(ph.read1ByteTxRx(port, 1, 65)) == 1
    assert ok(ph.ping(port, 1)) == 1020
    ph.write1ByteTxOnly(port, 1, 68, 2)
    assert ok(ph.read1ByteTxRx(port, 1, 68)) == 2


def test_set_id_answers_from_new_id(sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 2, 7, 20))
    assert ph.ping(port, 2)[1] == COMM_RX_TIMEOUT
    assert ok(ph.ping(port, 20)) == 1060
    ok(ph.write1ByteTxRx(port, 20, 7, 2))
    assert ok(ph.ping(port, 2)) == 1060


def test_sdk_stuffing_defect_marked(sdk):
    """dynamixel-sdk 4.1.0's txPacket drops its own byte stuffing: data FF FF FD FD goes
    out unstuffed, and a spec-true servo (this mock) unstuffs it to FF FF FD, a 3-byte
    write. The same data sent with stride's stuffed encoder arrives intact."""
    port, ph = sdk
    data = [0xFF, 0xFF, 0xFD, 0xFD]
    ok(ph.writeTxRx(port, 1, 224, 4, [0, 0, 0, 0]))          # Indirect Data 1..4
    ok(ph.writeTxRx(port, 1, 224, 4, data))                  # sent unstuffed by the SDK (its defect)
    got = ok(ph.readTxRx(port, 1, 224, 4))
    assert got == [0xFF, 0xFF, 0xFD, 0x00], "the SDK defect would have to be fixed for 4 bytes to land"
    pkt = P.instruction(1, P.Inst.WRITE, P.write_params(224, bytes(data)))
    assert pkt.count(b"\xff\xff\xfd\xfd") == 1               # stuffed on the wire
    port.clearPort()
    port.writePort(list(pkt))
    dec = P.Decoder()
    for _ in range(200):
        dec.feed(bytes(port.readPort(64)))
        reply = dec.next()
        if reply:
            break
        time.sleep(0.002)
    assert reply is not None and reply.error == 0
    assert ok(ph.readTxRx(port, 1, 224, 4)) == data


def test_motion_follows_profile_velocity(sdk):
    port, ph = sdk
    ok(ph.write4ByteTxRx(port, 1, 112, 50))                   # 50 * 0.229 rpm = 1.2 rad/s
    ok(ph.write1ByteTxRx(port, 1, 64, 1))
    ok(ph.write4ByteTxRx(port, 1, 116, 2048 + 1024))
    peak = 0
    for _ in range(40):
        peak = max(peak, abs(ok(ph.read4ByteTxRx(port, 1, 128))))
        time.sleep(0.005)
    assert 40 <= peak <= 51                                   # moving, never above the profile velocity
    assert math.isclose(50 * 0.229 * 2 * math.pi / 60, 1.199, rel_tol=1e-3)


def test_clear_multi_turn(mock, sdk):
    port, ph = sdk
    ok(ph.write1ByteTxRx(port, 1, 11, 4))                    # extended position
    mock.control(f"pose 1 {3 * 2 * math.pi + 0.5}")          # three turns and a bit
    assert ok(ph.read4ByteTxRx(port, 1, 132)) > 3 * 4096
    ok(ph.clearMultiTurn(port, 1))
    pos = ok(ph.read4ByteTxRx(port, 1, 132))
    assert abs(pos - (2048 + 0.5 / (2 * math.pi) * 4096)) <= 1
