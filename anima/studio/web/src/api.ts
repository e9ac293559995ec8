// A small typed wrapper over the studio's JSON API (docs/studio.md).

export class ApiError extends Error {
  status: number;
  error: string;
  path: string | null;
  rule: string | null;
  constructor(status: number, error: string, path: string | null = null, rule: string | null = null) {
    super(error);
    this.name = "ApiError";
    this.status = status;
    this.error = error;
    this.path = path;
    this.rule = rule;
  }
}

export class Api {
  base: string;
  constructor(base = "") {
    this.base = base.replace(/\/$/, "");
  }

  async request<T = any>(method: string, path: string, body?: unknown): Promise<T> {
    const init: RequestInit = { method, headers: {} };
    if (body !== undefined) {
      if (typeof body === "string") {
        (init.headers as Record<string, string>)["Content-Type"] = "application/yaml";
        init.body = body;
      } else {
        (init.headers as Record<string, string>)["Content-Type"] = "application/json";
        init.body = JSON.stringify(body);
      }
    }
    const res = await this.fetch(path, init);
    const text = await res.text();
    let data: any = null;
    if (text) {
      try {
        data = JSON.parse(text);
      } catch {
        data = { error: text };
      }
    }
    if (!res.ok) {
      const d = data && typeof data === "object" ? data : {};
      throw new ApiError(res.status, String(d.error ?? res.statusText), d.path ?? null, d.rule ?? null);
    }
    return data as T;
  }

  private async fetch(path: string, init: RequestInit): Promise<Response> {
    try {
      return await fetch(this.base + path, init);
    } catch (err) {
      throw new ApiError(0, `cannot reach the studio server: ${(err as Error).message}`);
    }
  }

  /** A file the server makes (a download): its bytes, or the API's error as an ApiError. */
  async blob(path: string): Promise<Blob> {
    const res = await this.fetch(path, { method: "GET" });
    if (res.ok) return res.blob();
    let d: any = {};
    try {
      d = JSON.parse(await res.text()) ?? {};
    } catch { /* not JSON: the status says it */ }
    throw new ApiError(res.status, String(d.error ?? res.statusText), d.path ?? null, d.rule ?? null);
  }

  get<T = any>(path: string): Promise<T> {
    return this.request<T>("GET", path);
  }
  put<T = any>(path: string, body?: unknown): Promise<T> {
    return this.request<T>("PUT", path, body);
  }
  post<T = any>(path: string, body?: unknown): Promise<T> {
    return this.request<T>("POST", path, body);
  }
  delete<T = any>(path: string): Promise<T> {
    return this.request<T>("DELETE", path);
  }

  /** A WebSocket URL for a server path (/ws/...), relative to the page's host. */
  wsUrl(path: string): string {
    const base = this.base || `${location.protocol}//${location.host}`;
    return base.replace(/^http/, "ws") + path;
  }
}

/** Encode each component of a workspace path (keeps the slashes). */
export function encPath(p: string): string {
  return p.split("/").map(encodeURIComponent).join("/");
}
