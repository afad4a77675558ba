//! A grid written by `write_vtu` is LZ4-compressed binary that vtkio's own reader turns back
//! into the same bits.

use vtu_output::vtkio::model::{Attribute, CellType, DataSet, ElementType, Piece, Vtk};
use vtu_output::{point_array, unstructured_grid, write_vtu};

#[test]
fn lz4_vtu_reads_back_bit_for_bit_and_is_smaller_than_raw() {
    // 40 000 points: the 3-component arrays span several of vtkio's 32 KB compression blocks
    let count = 40_000;
    let points: Vec<f64> = (0..3 * count).map(|i| (i as f64 * 1e-3).sin()).collect();
    let stress: Vec<f64> = (0..9 * count).map(|i| 1e6 * (i as f64 * 7e-4).cos()).collect();
    let cells = (0..count as u64 / 4).map(|c| (CellType::Quad, (4 * c..4 * c + 4).collect()));
    let model = unstructured_grid(
        points.clone(),
        cells,
        vec![point_array("stress", ElementType::Tensors, stress.clone())],
        vec![],
    );
    let dir = std::env::temp_dir().join(format!("vtu-output-round-trip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join("grid.vtu");
    write_vtu(&path, model).expect("written");
    let bytes = std::fs::read(&path).expect("read");
    let head = String::from_utf8_lossy(&bytes[..400]).into_owned();
    assert!(head.contains("vtkLZ4DataCompressor"), "{head}");
    // the uncompressed arrays alone, base64-encoded: points, stress, connectivity, offsets (8
    // bytes a value) and types (1 byte), x 4/3
    let raw = (3 * count + 9 * count + count + count / 4) * 8 + count / 4;
    assert!((bytes.len() as f64) < raw as f64 * 4.0 / 3.0, "{} bytes against {raw} raw", bytes.len());
    let back = Vtk::import(&path).expect("vtkio reads it");
    std::fs::remove_dir_all(&dir).expect("scratch removed");
    let DataSet::UnstructuredGrid { pieces, .. } = back.data else { panic!("not an unstructured grid") };
    let Piece::Inline(piece) = pieces.into_iter().next().expect("one piece") else { panic!("not inline") };
    let read_points: Vec<f64> = piece.points.cast_into().expect("f64 points");
    assert!(read_points.iter().zip(&points).all(|(a, b)| a.to_bits() == b.to_bits()));
    let Attribute::DataArray(array) = &piece.data.point[0] else { panic!("not a data array") };
    let read_stress: Vec<f64> = array.data.clone().cast_into().expect("f64 stress");
    assert_eq!(read_stress.len(), stress.len());
    assert!(read_stress.iter().zip(&stress).all(|(a, b)| a.to_bits() == b.to_bits()));
}
