/**
 * A study package's identity: the sha256 of its manifest (which lists every chunk's size and
 * sha256, so it names every byte of the package) and the package's total size. Invites and the
 * scene document carry it; a study fetched from peers is verified against it. Pure.
 */
export interface StudyIdentity {
  /** sha256 of manifest.json, lowercase hex. */
  id: string;
  /** The manifest's bytes plus every chunk's, as the manifest declares them. */
  bytes: number;
}

export const STUDY_ID = /^[0-9a-f]{64}$/;
/** No package is larger (the manifest's own caps allow far less GPU memory than this). */
export const MAX_STUDY_BYTES = 64 * 1024 ** 3;

/** An identity as it travels in a link: `<id>.<bytes>`. */
export const studyRef = (s: StudyIdentity) => `${s.id}.${s.bytes}`;

/** Parse `<id>.<bytes>`; throws with what is wrong. */
export function parseStudyRef(ref: string): StudyIdentity {
  const m = /^([0-9a-f]{64})\.(\d{1,15})$/.exec(ref);
  const bytes = m ? Number(m[2]) : NaN;
  if (!m || !(bytes > 0 && bytes <= MAX_STUDY_BYTES))
    throw new Error('the study identity is malformed (sha256 of the manifest, then its size)');
  return { id: m[1]!, bytes };
}

export const isStudyIdentity = (v: unknown): v is StudyIdentity =>
  !!v &&
  typeof v === 'object' &&
  typeof (v as StudyIdentity).id === 'string' &&
  STUDY_ID.test((v as StudyIdentity).id) &&
  Number.isSafeInteger((v as StudyIdentity).bytes) &&
  (v as StudyIdentity).bytes > 0 &&
  (v as StudyIdentity).bytes <= MAX_STUDY_BYTES;

/** For people: the first 12 hex digits and the size in MB. */
export const describeStudy = (s: StudyIdentity) =>
  `${s.id.slice(0, 12)}… (${(s.bytes / 1e6).toFixed(1)} MB)`;
