// fallgen's service worker: after one visit every asset of this build is in a cache named by
// the build's version, so the app opens and generates with the network off. A new build has a
// new version (scripts/precache writes it into this file), installs its own cache and drops
// the old one. Only same-origin GET requests are answered; nothing else is touched.
const VERSION = '__FALLGEN_VERSION__';
const CACHE = `fallgen-${VERSION}`;

self.addEventListener('install', (event) => {
  event.waitUntil((async () => {
    const list = await (await fetch('precache.json', { cache: 'no-store' })).json();
    const cache = await caches.open(CACHE);
    // Trunk names the app's script and wasm by their content: the copies the page just
    // fetched are right. Every other file is asked again with its validators (a 304 costs no
    // body), so a copy from an older build in the HTTP cache is never kept.
    const hashed = /-[0-9a-f]{8,}(_bg\.wasm|\.js)$/;
    await cache.addAll(list.files.map((f) => new Request(f, { cache: hashed.test(f) ? 'default' : 'no-cache' })));
    await self.skipWaiting();
  })());
});

self.addEventListener('activate', (event) => {
  event.waitUntil((async () => {
    for (const key of await caches.keys()) {
      if (key.startsWith('fallgen-') && key !== CACHE) await caches.delete(key);
    }
    await self.clients.claim();
  })());
});

self.addEventListener('fetch', (event) => {
  const req = event.request;
  const url = new URL(req.url);
  if (req.method !== 'GET' || url.origin !== self.location.origin) return;
  event.respondWith((async () => {
    const cache = await caches.open(CACHE);
    // The page itself is cached as './'; fragments never reach the server.
    const key = req.mode === 'navigate' ? './' : req;
    // The page glue imports the app's script again with `?restart=N` after a panic.
    const hit = await cache.match(key, { ignoreSearch: req.mode === 'navigate' || url.searchParams.has('restart') });
    if (hit) return hit;
    const res = await fetch(req);
    // Trials of the dataset are fetched one at a time; keep those that were seen.
    if (res.ok && url.pathname.includes('/dataset/')) await cache.put(req, res.clone());
    return res;
  })());
});
