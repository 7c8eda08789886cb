/**
 * A token bucket: a sustained rate plus a burst (the signaling server and the relay give one to
 * every connection). Pure; the clock is passed in.
 */
export interface TokenBucket {
  /** Take `n` tokens (one by default); false when there are fewer (the caller drops it). */
  take(n?: number): boolean;
}

export function createTokenBucket(
  perSecond: number,
  burst: number,
  now: () => number = Date.now,
): TokenBucket {
  let tokens = burst,
    last = now();
  return {
    take(n = 1) {
      const t = now();
      tokens = Math.min(burst, tokens + ((t - last) / 1000) * perSecond);
      last = t;
      if (tokens < n) return false;
      tokens -= n;
      return true;
    },
  };
}
