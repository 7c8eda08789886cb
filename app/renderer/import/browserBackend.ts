/**
 * The importer's itk-wasm calls in the browser: the same image-io, dicom and elastix pipelines as
 * in Node, fetched from our own origin (`pipelines/` beside index.html, copied there by the
 * build — never a CDN) and run in the calling thread, which is the import worker (webWorker:
 * false: no further workers).
 */
import {
  gdcmReadImage,
  metaReadImage,
  niftiReadImage,
  nrrdReadImage,
  setPipelinesBaseUrl as setImageIoBase,
} from '@itk-wasm/image-io';
import { readDicomTags, setPipelinesBaseUrl as setDicomBase } from '@itk-wasm/dicom';
import {
  defaultParameterMap,
  elastix,
  setPipelinesBaseUrl as setElastixBase,
  transformix,
} from '@itk-wasm/elastix';
import type { Image } from 'itk-wasm';
import {
  bytesOf,
  type ImportFile,
  type ItkBackend,
  type ParameterMap,
} from '../../../preprocess/import/io.ts';

/** Where the build puts each package's pipelines, under the app's base URL. */
export const PIPELINE_DIRS = { imageIo: 'image-io', dicom: 'dicom', elastix: 'elastix' } as const;

const binary = async (f: ImportFile) => ({ path: f.name, data: await bytesOf(f) });

function checked(r: { couldRead: unknown; image: Image }, what: string): Image {
  if (r.couldRead === false || !r.image) throw new Error(`not a readable ${what} file`);
  return r.image;
}

/** `base`: absolute URL of the pipelines folder (ends in '/'). */
export function browserBackend(base: string): ItkBackend {
  setImageIoBase(new URL(PIPELINE_DIRS.imageIo, base).href);
  setDicomBase(new URL(PIPELINE_DIRS.dicom, base).href);
  setElastixBase(new URL(PIPELINE_DIRS.elastix, base).href);
  const here = { webWorker: false } as const;
  return {
    readsDetachedData: false,
    async readImage(f, format) {
      const read =
        format === 'nifti' ? niftiReadImage : format === 'nrrd' ? nrrdReadImage : metaReadImage;
      return checked(await read(await binary(f), here), format);
    },
    async readDicomTags(f, tags) {
      return (await readDicomTags(await binary(f), { ...here, tagsToRead: { tags } })).tags;
    },
    async readDicomImage(f) {
      return checked(await gdcmReadImage(await binary(f), here), 'DICOM');
    },
    async defaultParameterMap(kind, o) {
      return (await defaultParameterMap(kind, { ...here, ...o })).parameterMap as ParameterMap;
    },
    async elastix(pms, fixed, moving) {
      const r = await elastix(pms, { ...here, fixed, moving });
      return r.transformParameterObject as ParameterMap[];
    },
    async transformix(moving, tp) {
      return (await transformix(moving, tp, here)).result;
    },
  };
}
