import { afterEach, describe, expect, it, vi } from "vitest";
import { Api, ApiError, encPath } from "./api";

function answer(status: number, body: unknown) {
  return vi.fn(async () => new Response(typeof body === "string" ? body : JSON.stringify(body), { status }));
}

afterEach(() => vi.unstubAllGlobals());

describe("the API wrapper", () => {
  it("returns the JSON of a 2xx answer and sends JSON or YAML bodies", async () => {
    const fetch = answer(200, { ok: 1 });
    vi.stubGlobal("fetch", fetch);
    const api = new Api("http://x");
    expect(await api.post("/api/check", { a: 1 })).toEqual({ ok: 1 });
    const [url, init] = fetch.mock.calls[0] as unknown as [string, RequestInit];
    expect(url).toBe("http://x/api/check");
    expect(init.method).toBe("POST");
    expect((init.headers as Record<string, string>)["Content-Type"]).toBe("application/json");
    expect(init.body).toBe('{"a":1}');
    await api.put("/api/specs/a.yaml", "character: walker\n");
    const init2 = (fetch.mock.calls[1] as unknown as [string, RequestInit])[1];
    expect((init2.headers as Record<string, string>)["Content-Type"]).toBe("application/yaml");
  });
  it("throws ApiError with status, error, path and rule", async () => {
    vi.stubGlobal("fetch", answer(422, {
      error: "rewards[1].tol_max: must be greater than tol_min (got 0.5 <= 2.0)",
      path: "rewards[1].tol_max", rule: "must be greater than tol_min (got 0.5 <= 2.0)",
    }));
    const err = await new Api().post("/api/check", {}).catch((e) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect(err).toMatchObject({ status: 422, path: "rewards[1].tol_max", rule: "must be greater than tol_min (got 0.5 <= 2.0)" });
    expect(err.error).toContain("rewards[1].tol_max");
  });
  it("reads a non-JSON error and an unreachable server", async () => {
    vi.stubGlobal("fetch", answer(500, "Internal Server Error"));
    expect(await new Api().get("/api").catch((e) => e)).toMatchObject({ status: 500, error: "Internal Server Error", path: null });
    vi.stubGlobal("fetch", vi.fn(async () => { throw new TypeError("Failed to fetch"); }));
    expect(await new Api().get("/api").catch((e) => e)).toMatchObject({ status: 0 });
  });
  it("encodes path components, keeping the slashes", () => {
    expect(encPath("sub/my spec.yaml")).toBe("sub/my%20spec.yaml");
  });
});
