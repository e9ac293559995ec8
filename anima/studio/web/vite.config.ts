import { defineConfig } from "vite";

// The built page goes to anima/studio/static/ (served by `anima studio`).
// `npm run dev` serves it on :5173 and proxies the API to a running studio
// (start it with ANIMA_STUDIO_ORIGINS=http://localhost:5173, see docs/studio.md).
const studio = process.env.ANIMA_STUDIO_URL ?? "http://127.0.0.1:8765";

export default defineConfig({
  base: "./",
  build: {
    outDir: "../static",
    emptyOutDir: true,
    chunkSizeWarningLimit: 2000,
  },
  server: {
    proxy: {
      "/api": { target: studio, changeOrigin: false },
      "/ws": { target: studio.replace(/^http/, "ws"), ws: true },
    },
  },
  test: {
    include: ["src/**/*.test.ts"],
    environment: "node",
  },
} as any);
