import { describe, expect, it } from "vitest";
import { PlayClient, playUrl, pushForce, type SocketLike } from "./client";
import { FakeClock } from "./fakeclock";

class FakeSocket implements SocketLike {
  readyState = 0;
  sent: any[] = [];
  closed: [number | undefined, string | undefined] | null = null;
  onopen: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason: string }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;
  constructor(readonly url: string) {}
  send(data: string) {
    this.sent.push(JSON.parse(data));
  }
  close(code?: number, reason?: string) {
    this.closed = [code, reason];
  }
  // the server's side
  accept() {
    this.readyState = 1;
    this.onopen?.({});
  }
  deliver(msg: unknown) {
    this.onmessage?.({ data: typeof msg === "string" ? msg : JSON.stringify(msg) });
  }
  drop(code: number, reason = "") {
    this.readyState = 3;
    this.onclose?.({ code, reason });
  }
}

const HELLO = {
  type: "hello", ctrl_dt: 0.025, step: 1000, channels: ["LeftHand.x", "LeftHand.y", "LeftHand.z"],
  items: [{ label: "LeftHand", kind: "position", min: [0, 0, 0.9], max: [1, 1, 1.5], generation: "x" }],
  push: { impulse_s: 0.1, max_force: 5000 }, bodies: ["pelvis"], geoms: [],
};

function frame(t: number) {
  return { type: "frame", t, step: Math.round(t / 0.025), paused: false, bodies: { pelvis: [0, 0, 1, 1, 0, 0, 0] },
    targets: { LeftHand: [0.2, 0.3, 1.0] }, values: { LeftHand: [0.2, 0.3, 1.1] }, held: [], episodes: 0, falls: 0, events: [] };
}

function connect() {
  const clock = new FakeClock();
  let sock!: FakeSocket;
  const log: string[] = [];
  const client = new PlayClient("ws://h/ws/play/r1", {
    open: () => log.push("open"),
    hello: (h) => log.push(`hello ${h.step}`),
    frame: (f) => log.push(`frame ${f.step}`),
    ack: (of) => log.push(`ack ${of}`),
    error: (m) => log.push(`error ${m}`),
    close: (c) => log.push(`close ${c.code} ${c.reason}`),
  }, { factory: (u) => (sock = new FakeSocket(u)), clock });
  return { client, sock, log, clock };
}

describe("PlayClient", () => {
  it("builds the socket's address on the page's host", () => {
    expect(playUrl({ protocol: "http:", host: "127.0.0.1:8765" }, "r 1")).toBe("ws://127.0.0.1:8765/ws/play/r%201");
    expect(playUrl({ protocol: "https:", host: "x" }, "a")).toBe("wss://x/ws/play/a");
  });

  it("keeps the hello, the last frame and the frame rate", () => {
    const { client, sock, log, clock } = connect();
    expect(sock.url).toBe("ws://h/ws/play/r1");
    expect(client.send({ type: "pause" })).toBe(false); // not open yet: nothing sent
    sock.accept();
    sock.deliver(HELLO);
    for (let i = 1; i <= 81; i++) {
      clock.advance(25);
      sock.deliver(frame(i * 0.025));
    }
    expect(client.hello?.items[0].label).toBe("LeftHand");
    expect(client.lastFrame?.step).toBe(81);
    expect(client.frames).toBe(81);
    expect(client.rate()).toBeCloseTo(40, 5);
    expect(log.slice(0, 3)).toEqual(["open", "hello 1000", "frame 1"]);
  });

  it("reports server errors and bad messages, and stays usable", () => {
    const { client, sock, log } = connect();
    sock.accept();
    sock.deliver({ type: "error", error: "label: 'X' is not a real-time item" });
    sock.deliver("{nope");
    sock.deliver({ type: "weird" });
    expect(client.errors).toEqual([
      "label: 'X' is not a real-time item",
      "server sent a message that is not JSON",
      'server sent an unknown message type: "weird"',
    ]);
    expect(log.filter((l) => l.startsWith("error")).length).toBe(3);
    expect(client.reset()).toBe(true);
    expect(sock.sent).toEqual([{ type: "reset" }]);
  });

  it("throttles sets per label and sends the last value", () => {
    const { client, sock, clock } = connect();
    sock.accept();
    for (let i = 0; i < 100; i++) {
      client.set("LeftHand.z", 0.9 + i * 0.006);
      clock.advance(10);
    }
    clock.advance(100);
    const sets = sock.sent.filter((m) => m.type === "set");
    expect(sets.length).toBeGreaterThanOrEqual(19);
    expect(sets.length).toBeLessThanOrEqual(22);
    expect(sets[sets.length - 1]).toEqual({ type: "set", label: "LeftHand.z", value: 0.9 + 99 * 0.006 });
    expect(client.targets["LeftHand.z"]).toBeCloseTo(1.494);
  });

  it("sends the other commands as the protocol says", () => {
    const { client, sock } = connect();
    sock.accept();
    client.setNow("Pelvis", [1, 2]);
    client.set("LeftHand.x", 0.3);
    client.release("LeftHand");
    client.pause();
    client.resume();
    client.push(pushForce("left", 400));
    client.release();
    expect(sock.sent).toEqual([
      { type: "set", label: "Pelvis", value: [1, 2] },
      { type: "set", label: "LeftHand.x", value: 0.3 },
      { type: "release", label: "LeftHand" },
      { type: "pause" },
      { type: "resume" },
      { type: "push", force: [0, 400, 0] },
      { type: "release" },
    ]);
    expect(client.targets).toEqual({});
    expect(pushForce("forward", 300)).toEqual([300, 0, 0]);
    expect(pushForce("right", 300)).toEqual([0, -300, 0]);
  });

  it("reports the close and sends nothing after it", () => {
    const { client, sock, log } = connect();
    sock.accept();
    sock.drop(1008, "");
    expect(client.state).toBe("closed");
    expect(log[log.length - 1]).toBe("close 1008 ");
    expect(client.pause()).toBe(false);
    client.close(); // already closed: no second close
    expect(sock.closed).toBeNull();
  });
});
